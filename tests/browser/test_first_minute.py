"""What a new user meets in the first minute, in Chromium: the loading message, the tab title,
the Press Play hint; and ``agv serve`` printing its URL only once the page is ready."""

import socket
import subprocess
import threading
import urllib.request

from playwright.sync_api import sync_playwright

from agv_core.sim.scenario import load
from app.catalogue import DEFAULT_SCENARIO
from app.headless import launch
from app.page import LOADING, TITLE
from app.panel import PLAY_HINT
from app.server import PlannerApp
from tests.browser.test_web_planner import wait_for
from tests.cli import AGV

HINT = PLAY_HINT.replace("**", "").split(" (")[0]  # "Press Play to start the run"


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_the_page_says_it_is_loading_then_press_play():
    port = free_port()
    built: list[PlannerApp] = []
    errors: list[BaseException] = []

    def build() -> None:
        try:
            app = PlannerApp(load(DEFAULT_SCENARIO), port=port)
            app.start()
            built.append(app)
        except BaseException as exc:  # reported by the test below
            errors.append(exc)

    builder = threading.Thread(target=build)
    builder.start()
    try:
        with sync_playwright() as p:
            browser = launch(p)
            page = browser.new_page(viewport={"width": 640, "height": 400})
            wait_for(lambda: _answers(port), 60, "the server to listen")
            response = page.goto(f"http://127.0.0.1:{port}")
            assert page.title() == TITLE
            # In the page from its first byte, until the client replaces it with the panel,
            # which says it too until the planner is ready (how long depends on the machine).
            assert LOADING in response.text()
            builder.join(timeout=120)
            assert not errors, errors
            page.get_by_text(HINT).wait_for(state="visible", timeout=60000)
            assert page.get_by_text(LOADING).count() == 0
            assert page.title() == TITLE
            built[0].runner.play()
            page.get_by_text(HINT).wait_for(state="hidden", timeout=60000)
            browser.close()
    finally:
        builder.join(timeout=120)
        for app in built:
            app.stop()


def _answers(port: int) -> bool:
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=1.0):
            return True
    except OSError:
        return False


# Set when the panel (not the page's own placeholder, #agv-loading) says it is loading.
PANEL_LOADING = f"""(() => {{
  window.__panelLoading = false;
  new MutationObserver(() => {{
    if (!document.getElementById('agv-loading') && document.body
        && document.body.innerText.includes({LOADING!r})) window.__panelLoading = true;
  }}).observe(document.documentElement, {{childList: true, subtree: true, characterData: true}});
}})();"""


def test_serve_prints_only_its_own_url_line_once_the_page_is_ready():
    process = subprocess.Popen(
        [AGV, "serve", "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    try:
        line = process.stdout.readline()
        assert line.startswith(
            "agv serve: paper_s1 (variable speed, work budget) at http://127.0.0.1:"
        )
        url = line.rsplit(" ", 1)[1].strip()
        with sync_playwright() as p:  # opened at once, as a user clicks the printed URL
            browser = launch(p)
            page = browser.new_page(viewport={"width": 640, "height": 400})
            page.add_init_script(PANEL_LOADING)
            page.goto(url)
            # The panel comes with the hint, and never said it was still loading: the scene
            # was ready before the URL was printed (a URL printed early shows the panel's
            # "Loading the planner..." until the first scene is drawn).
            page.get_by_text(HINT).wait_for(state="visible", timeout=60000)
            assert page.title() == TITLE
            assert page.evaluate("() => window.__panelLoading") is False
            page.wait_for_function(
                "() => '/truck' in window.__viserMutable.nodeRefFromName", timeout=60000
            )
            browser.close()
        with urllib.request.urlopen(url, timeout=30) as response:
            html = response.read().decode()
        assert f"<title>{TITLE}</title>" in html and LOADING in html
    finally:
        process.terminate()
        process.wait(timeout=30)
