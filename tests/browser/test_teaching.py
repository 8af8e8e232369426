"""The planner as a teaching and what-if tool, in Chromium: the legend, the sliders' tooltips,
the ray and edit choices, the camera, the scenarios, the timeline and the edits.

Software WebGL renders a few frames a second, so the page is small and every wait is on a
condition, never a fixed sleep.
"""

import pytest
from playwright.sync_api import sync_playwright

from agv_core.planning.settings import Weights
from agv_core.sim.scenario import load
from app.headless import launch, open_planner
from app.legend import legend_entries
from app.server import DEFAULT_SCENARIO, PlannerApp
from tests.browser.test_web_planner import SLIDER_NEAR_LABEL, wait_for


@pytest.fixture(scope="module")
def session():
    app = PlannerApp(load(DEFAULT_SCENARIO), port=0)
    app.start()
    app.runner.step()
    wait_for(lambda: app.runner.view().cycle >= 1, 120, "the first replan")
    with sync_playwright() as p:
        browser = launch(p)
        page = open_planner(browser, app.port, 800, 600)
        page.wait_for_function(
            "() => window.__viserMutable && '/truck' in window.__viserMutable.nodeRefFromName",
            timeout=60000,
        )
        yield app, page
        browser.close()
    app.stop()


def test_the_legend_names_every_colour(session):
    _, page = session
    page.get_by_text("Legend", exact=True).click()
    for _swatch, what in legend_entries():
        page.get_by_text(what, exact=True).wait_for(state="visible", timeout=30000)
    names = [what for _, what in legend_entries()]
    for needed in (
        "truck",
        "obstacles",
        "LIDAR ray: hit",
        "LIDAR ray: no hit",
        "driven path",
        "feasible opening",
        "infeasible opening",
        "the chosen sequence",
        "chosen candidate trajectory",
        "failed candidates",
        "ghost: the baseline run's path",
    ):
        assert needed in names
    page.get_by_text("Legend", exact=True).click()  # fold it again for the other tests


def test_a_slider_shows_what_it_weighs_its_equation_and_default(session):
    _, page = session
    assert page.evaluate(SLIDER_NEAR_LABEL, "w_goal")
    page.locator("[data-test-slider='w_goal']").hover()
    tooltip = page.get_by_role("tooltip")
    tooltip.wait_for(state="visible", timeout=30000)
    text = tooltip.inner_text()
    assert "s_T/s_0" in text and "Eq. (26), (27)" in text
    assert f"Default {Weights().w_goal:g}" in text
    page.mouse.move(1, 1)
    tooltip.wait_for(state="hidden", timeout=30000)
