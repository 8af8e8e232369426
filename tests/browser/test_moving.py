"""A moving obstacle in Chromium: the crossing box's scene node moves as the run steps, its
velocity arrow is drawn, the velocity mode of Edit field puts a gizmo at the arrow's tip, and
dragging that gizmo with the mouse sets the velocity (Undo takes it back).

The box starts with its centroid at (-40, 80) and travels at (5, 0) m/s
(assets/scenarios/crossing.toml). Every wait is on a condition, never a fixed sleep.
"""

import pytest
from playwright.sync_api import sync_playwright

from agv_core.sim.scenario import load
from app.catalogue import SCENARIOS
from app.headless import launch, open_planner
from app.server import PlannerApp
from tests.browser.test_teaching import choose
from tests.browser.test_web_planner import GIZMO_SHOWN, drag_x_arrow, wait_for

BOX_X = """() => {
  const o = window.__viserMutable.nodeRefFromName['/obstacles/o0'];
  return o ? o.position.x : null;
}"""
HAS = "(name) => !!window.__viserMutable && name in window.__viserMutable.nodeRefFromName"


@pytest.fixture(scope="module")
def session():
    app = PlannerApp(load(SCENARIOS / "crossing.toml"), port=0)
    app.start()
    with sync_playwright() as p:
        browser = launch(p)
        page = open_planner(browser, app.port, 800, 600)
        page.wait_for_function(HAS, arg="/obstacles/o0/velocity", timeout=60000)
        yield app, page
        browser.close()
    app.stop()


def test_the_crossing_box_moves_with_its_arrow_when_the_run_steps(session):
    app, page = session
    assert page.evaluate(BOX_X) == pytest.approx(-40.0, abs=1e-3)  # t = 0
    for _ in range(2):
        cycle = app.runner.view().cycle
        page.get_by_role("button", name="Step").click()
        wait_for(lambda c=cycle: app.runner.view().cycle > c, 120, "a replan")
    t = app.runner.view().t
    assert t > 0.0
    moved = f"() => Math.abs(({BOX_X})() - {-40.0 + 5.0 * t}) < 1e-3"  # (-40, 80) + (5, 0) t
    page.wait_for_function(moved, timeout=60000)
    assert page.evaluate(HAS, "/obstacles/o0/velocity")
    choose(page, "Edit field", "velocity")
    page.wait_for_function(GIZMO_SHOWN, arg="/obstacles/o0/tip", timeout=60000)
    page.wait_for_function(f"() => Math.abs(({BOX_X})() + 40.0) < 1e-3", timeout=60000)
    choose(page, "Edit field", "off")
    page.wait_for_function(moved, timeout=60000)


def test_dragging_the_arrows_tip_with_the_mouse_sets_the_velocity(session):
    app, page = session
    choose(page, "Edit field", "velocity")
    page.wait_for_function(GIZMO_SHOWN, arg="/obstacles/o0/tip", timeout=60000)
    drag_x_arrow(page, "/obstacles/o0/tip", 4.2)  # on its x arrow (scale 6)
    wait_for(
        lambda: app.runner.scenario.obstacles[0].velocity[0] > 6.0,
        what="a faster box (the tip dragged towards +x)",
    )
    vx, vy = app.runner.scenario.obstacles[0].velocity
    assert abs(vy) < 0.5 * (vx - 5.0)  # along the dragged axis
    wait_for(lambda: app.runner.sim.world.velocities == ((vx, vy),), what="the world")
    page.get_by_role("button", name="Undo last edit").click()
    wait_for(
        lambda: app.runner.scenario.obstacles[0].velocity == (5.0, 0.0),
        what="the velocity undone",
    )
    choose(page, "Edit field", "off")
    page.get_by_role("button", name="Chase").click()
    page.set_viewport_size({"width": 800, "height": 600})
