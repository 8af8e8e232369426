"""The web planner in a real browser: Debian's Chromium driven by Playwright.

Software WebGL renders a few frames a second, so the page is small and every wait is on a
condition, never a fixed sleep.
"""

import http.server
import io
import threading
import time
from urllib.parse import urlparse

import matplotlib.image
import numpy as np
import pytest
import viser
from playwright.sync_api import sync_playwright

from agv_core.sim.scenario import load
from app.catalogue import DEFAULT_SCENARIO, SCENARIOS
from app.headless import launch, next_frames, open_planner
from app.server import PlannerApp

# Small, because under software WebGL the page takes seconds per MB to send a file (the
# documented limit is tested over a websocket in tests/app/test_exposure.py).
UPLOAD_LIMIT = 64 * 1024
UPLOAD = "Upload scenario (.toml)"
OPEN_WEBSOCKET = """([port, protocol]) => new Promise(done => {
  const ws = new WebSocket(`ws://127.0.0.1:${port}`, [protocol]);
  ws.onopen = () => { done('open'); ws.close(); };
  ws.onerror = () => done('refused');
})"""

SCENE_NODES = (
    "/truck",
    "/obstacles/o0/prism",
    "/obstacles/o1/prism",
    "/lidar/rays",
    "/regions/chosen",
    "/regions/opening",
    "/trajectories/chosen",
    "/goal/arrow",
)
PROJECT = """([name, dx, dy]) => {
  const m = window.__viserMutable;
  const o = m.nodeRefFromName[name];
  o.updateMatrixWorld(true);
  const v = o.position.clone().set(dx, dy, 0);
  o.localToWorld(v);
  v.project(m.camera);
  const r = m.canvas.getBoundingClientRect();
  return [r.left + (v.x + 1) / 2 * r.width, r.top + (1 - v.y) / 2 * r.height];
}"""
ON_SCREEN = """(names) => {
  const m = window.__viserMutable;
  return names.every(n => {
    const o = m.nodeRefFromName[n];
    o.updateMatrixWorld(true);
    const p = o.getWorldPosition(o.position.clone()).project(m.camera);
    return Math.abs(p.x) < 1 && Math.abs(p.y) < 1;
  });
}"""
GIZMO_LINES = """(name) => {
  const o = window.__viserMutable.nodeRefFromName[name];
  let n = 0;
  if (o) o.traverse(c => { if (c.type === 'Line2') n++; });
  return n;
}"""  # a gizmo's handles are Line2 objects; a plain prism has none
GIZMO_SHOWN = f"(name) => ({GIZMO_LINES})(name) > 0"
SLIDER_NEAR_LABEL = """(label) => {
  for (const s of document.querySelectorAll('[role=slider]')) {
    let e = s;
    while (e && !(e.innerText || '').includes(label)) e = e.parentElement;
    if (e && e.querySelectorAll('[role=slider]').length === 1) {
      s.setAttribute('data-test-slider', label);
      return true;
    }
  }
  return false;
}"""


def wait_for(condition, timeout: float = 60.0, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


@pytest.fixture(scope="module")
def session():
    app = PlannerApp(load(DEFAULT_SCENARIO), port=0, upload_limit=UPLOAD_LIMIT)
    app.start()
    app.runner.step()
    wait_for(lambda: app.runner.view().cycle >= 1, 120, "the first replan")
    requests: list[str] = []
    with sync_playwright() as p:
        browser = launch(p)

        def record(page) -> None:
            page.on("request", lambda r: requests.append(r.url))
            page.on("websocket", lambda ws: requests.append(ws.url))

        page = open_planner(browser, app.port, on_page=record)
        yield app, page, requests
        browser.close()
    app.stop()


def test_the_scene_graph_holds_the_planner_objects(session):
    _, page, _ = session
    page.wait_for_function(
        "(names) => window.__viserMutable"
        " && names.every(n => n in window.__viserMutable.nodeRefFromName)",
        arg=list(SCENE_NODES),
        timeout=60000,
    )
    counts = page.evaluate("""() => {
        const m = window.__viserMutable.nodeRefFromName;
        let n = 0;
        for (const k in m) if (k.startsWith('/obstacles/o') && k.endsWith('/prism')) n++;
        return n;
    }""")
    assert counts == 3


def test_a_second_tab_sees_the_same_scene(session):
    app, page, _ = session
    second = open_planner(page.context.browser, app.port, 640, 400)
    second.wait_for_function(
        "(names) => window.__viserMutable"
        " && names.every(n => n in window.__viserMutable.nodeRefFromName)",
        arg=list(SCENE_NODES),
        timeout=60000,
    )
    assert len(app.server.get_clients()) == 2
    second.close()


def test_a_slider_moved_with_the_keyboard_changes_the_planner(session):
    app, page, _ = session
    assert page.evaluate(SLIDER_NEAR_LABEL, "U_threshold")
    before = app.runner.settings.U_threshold
    slider = page.locator("[data-test-slider='U_threshold']")
    slider.focus()
    for _ in range(4):
        page.keyboard.press("ArrowLeft")
    wait_for(
        lambda: app.runner.settings.U_threshold == before - 2.0,
        what="U_threshold in the planner",
    )


def drag_x_arrow(page, node: str, along: float) -> None:
    """In Top view, drag the gizmo ``node`` by its x arrow (grabbed ``along`` metres from its
    centre) 40 px to the right, a frame between mouse events, as a user does."""
    page.set_viewport_size({"width": 1400, "height": 600})  # the field left of the panel
    page.get_by_role("button", name="Top view").click()  # as a user edits a field
    page.wait_for_function(ON_SCREEN, arg=[node], timeout=60000)
    next_frames(page, 3)
    x, y = page.evaluate(PROJECT, [node, along, 0.0])
    page.mouse.move(x, y)
    next_frames(page)
    page.mouse.down()
    next_frames(page)
    for k in range(1, 11):
        page.mouse.move(x + 4 * k, y)
        next_frames(page)
    page.mouse.up()


def test_an_obstacle_dragged_with_the_mouse_moves_in_the_world(session):
    app, page, _ = session
    before = app.runner.sim.world.obstacles[0].centroid
    app.panel.edit.value = "move"  # gizmos only in the Edit field mode
    page.wait_for_function(GIZMO_SHOWN, arg="/obstacles/o0", timeout=60000)
    drag_x_arrow(page, "/obstacles/o0", 7.0)  # on the x arrow (scale 10)
    wait_for(
        lambda: app.runner.sim.world.obstacles[0].centroid.x > before.x + 1.0,
        what="the obstacle to move right",
    )
    after = app.runner.sim.world.obstacles[0].centroid
    assert abs(after.y - before.y) < 0.5 * (after.x - before.x)
    page.get_by_role("button", name="Chase").click()
    page.set_viewport_size({"width": 800, "height": 500})


def test_a_screenshot_is_not_blank(session):
    _, page, _ = session
    image = matplotlib.image.imread(io.BytesIO(page.screenshot()), format="png")
    canvas = image[:, : int(image.shape[1] * 0.5), :3]
    assert canvas.std() > 0.02
    assert len(np.unique((canvas * 32).astype(int).reshape(-1, 3), axis=0)) > 20


class OtherSite(http.server.BaseHTTPRequestHandler):
    """Another web page served on this machine (any local app or dev server)."""

    def do_GET(self) -> None:
        body = b"<html><body>another site</body></html>"
        self.send_response(200)
        self.send_header("Content-Type", "text/html")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *args) -> None:
        pass


@pytest.fixture
def other_site():
    site = http.server.ThreadingHTTPServer(("127.0.0.1", 0), OtherSite)
    threading.Thread(target=site.serve_forever, daemon=True).start()
    yield f"http://127.0.0.1:{site.server_port}"
    site.shutdown()
    site.server_close()


def test_a_page_of_another_site_cannot_open_the_planners_websocket(session, other_site, capfd):
    app, page, _ = session
    protocol = f"viser-v{viser.__version__}"
    assert page.evaluate(OPEN_WEBSOCKET, [app.port, protocol]) == "open"  # the planner's page
    other = page.context.browser.new_page(viewport={"width": 320, "height": 200})
    other.goto(other_site)
    assert other.evaluate(OPEN_WEBSOCKET, [app.port, protocol]) == "refused"
    other.close()
    assert f"refused a connection from Origin '{other_site}'" in capfd.readouterr().err


def test_an_upload_over_the_limit_is_refused_and_the_button_works_again(session, tmp_path):
    app, page, _ = session
    before = app.runner.scenario
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * (UPLOAD_LIMIT + 1))
    page.set_input_files("input[type=file]", str(big))
    page.get_by_text("Upload refused").wait_for(timeout=60000)
    assert page.get_by_text("big.toml has").count() == 1  # the reason, in this tab
    assert page.get_by_role("button", name=UPLOAD).is_enabled()
    assert page.get_by_text("File uploaded successfully").count() == 0
    assert app.runner.scenario is before


def pick(page, label: str) -> None:
    """Pick ``label`` in the Scenario dropdown with the mouse."""
    page.get_by_label("Scenario", exact=True).click()
    page.get_by_role("option", name=label, exact=True).click()


def test_an_uploaded_scenario_is_shown_in_the_dropdown_and_can_be_picked_again(session, tmp_path):
    app, page, _ = session
    mine = tmp_path / "mine.toml"
    mine.write_text((SCENARIOS / "paper_s2.toml").read_text().replace("paper_s2", "mine"))
    page.set_input_files("input[type=file]", str(mine))
    wait_for(lambda: app.runner.sim.scenario.name == "mine", what="the upload to load")
    dropdown = page.get_by_label("Scenario", exact=True)
    wait_for(lambda: dropdown.input_value() == "mine", what="the dropdown to show it")
    pick(page, "paper_s2")
    wait_for(lambda: app.runner.sim.scenario.name == "paper_s2", what="paper_s2 to load")
    pick(page, "mine")
    wait_for(lambda: app.runner.sim.scenario.name == "mine", what="the upload to load again")
    pick(page, "paper_s1")
    wait_for(lambda: app.runner.sim.scenario.name == "paper_s1", what="paper_s1 to load")


def test_no_request_leaves_localhost(session):
    _, _, requests = session
    assert requests
    for url in requests:
        parsed = urlparse(url)
        assert parsed.scheme in ("http", "ws", "data", "blob")
        if parsed.scheme in ("http", "ws"):
            assert parsed.hostname in ("127.0.0.1", "localhost"), url
