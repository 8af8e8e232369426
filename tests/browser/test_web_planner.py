"""The web planner in a real browser: Debian's Chromium driven by Playwright.

Software WebGL renders a few frames a second, so the page is small and every wait is on a
condition, never a fixed sleep.
"""

import io
import time
from urllib.parse import urlparse

import matplotlib.image
import numpy as np
import pytest
from playwright.sync_api import sync_playwright

from agv_core.sim.scenario import load
from app.headless import launch, next_frames, open_planner
from app.server import DEFAULT_SCENARIO, PlannerApp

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
    app = PlannerApp(load(DEFAULT_SCENARIO), port=0)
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
    before = app.runner.sim.planner.settings.U_threshold
    slider = page.locator("[data-test-slider='U_threshold']")
    slider.focus()
    for _ in range(4):
        page.keyboard.press("ArrowLeft")
    wait_for(
        lambda: app.runner.sim.planner.settings.U_threshold == before - 2.0,
        what="U_threshold in the planner",
    )


def test_an_obstacle_dragged_with_the_mouse_moves_in_the_world(session):
    app, page, _ = session
    before = app.runner.sim.world.obstacles[0].centroid
    x, y = page.evaluate(PROJECT, ["/obstacles/o0", 4.2, 0.0])
    page.mouse.move(x, y)
    next_frames(page)
    page.mouse.down()
    next_frames(page)
    for k in range(1, 11):
        page.mouse.move(x + 4 * k, y)
        next_frames(page)
    page.mouse.up()
    wait_for(
        lambda: app.runner.sim.world.obstacles[0].centroid.x > before.x + 1.0,
        what="the obstacle to move right",
    )
    after = app.runner.sim.world.obstacles[0].centroid
    assert abs(after.y - before.y) < 0.5 * (after.x - before.x)


def test_a_screenshot_is_not_blank(session):
    _, page, _ = session
    image = matplotlib.image.imread(io.BytesIO(page.screenshot()), format="png")
    canvas = image[:, : int(image.shape[1] * 0.5), :3]
    assert canvas.std() > 0.02
    assert len(np.unique((canvas * 32).astype(int).reshape(-1, 3), axis=0)) > 20


def test_no_request_leaves_localhost(session):
    _, _, requests = session
    assert requests
    for url in requests:
        parsed = urlparse(url)
        assert parsed.scheme in ("http", "ws", "data", "blob")
        if parsed.scheme in ("http", "ws"):
            assert parsed.hostname in ("127.0.0.1", "localhost"), url
