"""The planner as a teaching and what-if tool, in Chromium: the legend, the sliders' tooltips,
the ray and edit choices, the camera, the scenarios, the timeline and the edits.

Software WebGL renders a few frames a second, so the page is small and every wait is on a
condition, never a fixed sleep.
"""

import json
import zipfile

import numpy as np
import pytest
from playwright.sync_api import sync_playwright

from agv_core.planning.settings import Weights
from agv_core.sim.scenario import load
from app import style
from app.catalogue import DEFAULT_SCENARIO
from app.headless import launch, next_frames, open_planner
from app.legend import legend_entries
from app.runner import WEB_PLANNER
from app.server import PlannerApp
from tests.browser.test_web_planner import (
    GIZMO_LINES,
    GIZMO_SHOWN,
    ON_SCREEN,
    PROJECT,
    SLIDER_NEAR_LABEL,
    wait_for,
)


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
        "chosen trajectory, by planned speed",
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


RAY_COUNT = """() => {
  const o = window.__viserMutable.nodeRefFromName['/lidar/rays'];
  let n = -1;
  if (o) o.traverse(c => { if (c.geometry && c.geometry.attributes.instanceStart)
      n = c.geometry.attributes.instanceStart.count; });
  return n;
}"""


def choose(page, label: str, option: str) -> None:
    """Pick ``option`` in the dropdown labelled ``label`` with the mouse."""
    page.get_by_label(label, exact=True).click()
    page.get_by_role("option", name=option, exact=True).click()


def test_rays_show_some_by_default_and_all_hits_or_none_on_request(session):
    app, page = session
    scan = app.runner.view().frame.scan
    n = len(scan.angles)
    some = len(range(0, n, 8))
    page.wait_for_function(f"() => ({RAY_COUNT})() === {some}", timeout=60000)
    choose(page, "LIDAR rays", "all")
    page.wait_for_function(f"() => ({RAY_COUNT})() === {n}", timeout=60000)
    choose(page, "LIDAR rays", "off")
    page.wait_for_function(f"() => ({RAY_COUNT})() === 1", timeout=60000)  # one empty segment
    assert app.scene.rays.points.shape[0] == 1 and not app.scene.rays.points.any()
    choose(page, "LIDAR rays", "some")
    page.wait_for_function(f"() => ({RAY_COUNT})() === {some}", timeout=60000)


def test_gizmos_show_only_in_the_edit_field_mode(session):
    app, page = session
    assert page.evaluate(GIZMO_LINES, "/obstacles/o0") == 0
    assert page.evaluate("() => '/obstacles/o0/prism' in window.__viserMutable.nodeRefFromName")
    choose(page, "Edit field", "move")
    page.wait_for_function(GIZMO_SHOWN, arg="/obstacles/o0", timeout=60000)
    moving = page.evaluate(GIZMO_LINES, "/obstacles/o0")
    choose(page, "Edit field", "turn")
    page.wait_for_function(
        f"(name) => ({GIZMO_LINES})(name) > 0 && ({GIZMO_LINES})(name) !== {moving}",
        arg="/obstacles/o0",
        timeout=60000,
    )
    assert app.scene.edit_mode == "turn"
    choose(page, "Edit field", "off")
    page.wait_for_function(
        f"(name) => ({GIZMO_LINES})(name) === 0", arg="/obstacles/o0", timeout=60000
    )


CAMERA = """() => {
  const m = window.__viserMutable;
  const truck = m.nodeRefFromName['/truck'];
  truck.updateMatrixWorld(true);
  const t = truck.getWorldPosition(truck.position.clone());
  const c = m.camera.position;
  const p = t.clone().project(m.camera);
  return {height: c.y, distance: c.distanceTo(t), ndc: [p.x, p.y]};
}"""  # three.js is Y-up


def step_and_wait(app, page, cycles: int = 1) -> None:
    for _ in range(cycles):
        cycle = app.runner.view().cycle
        app.runner.step()
        wait_for(lambda c=cycle: app.runner.view().cycle > c, 120, "a replan")
    state = app.runner.view().state
    page.wait_for_function(
        """(y) => { const m = window.__viserMutable; const t = m.nodeRefFromName['/truck'];
           t.updateMatrixWorld(true); return Math.abs(-t.getWorldPosition(t.position.clone()).x
           - y) < 3; }""",
        arg=state.Y,
        timeout=60000,
    )  # three.js's -x is the scene's y


def test_top_view_shows_the_whole_field_and_chase_follows_while_stepping(session):
    app, page = session
    page.get_by_role("button", name="Top view").click()
    page.wait_for_function(f"() => ({CAMERA})().height > 150", timeout=60000)
    assert page.evaluate(ON_SCREEN, ["/goal/marker", "/truck", "/obstacles/o2/prism"])
    page.get_by_role("button", name="Chase").click()
    page.wait_for_function(f"() => ({CAMERA})().height < 40", timeout=60000)
    # Zoom out with the wheel: the chase camera keeps that distance while the truck steps.
    page.mouse.move(200, 300)
    before = page.evaluate(CAMERA)
    for _ in range(4):
        page.mouse.wheel(0, 400)
        next_frames(page)
    wait_for(lambda: page.evaluate(CAMERA)["distance"] > before["distance"] * 1.3, 60, "the zoom")
    zoomed = page.evaluate(CAMERA)
    step_and_wait(app, page, 3)
    after = page.evaluate(CAMERA)
    assert after["distance"] == pytest.approx(zoomed["distance"], rel=0.1)
    assert after["ndc"] == pytest.approx(zoomed["ndc"], abs=0.1)
    # Free: the camera stays where it is and the truck drives on.
    page.get_by_role("button", name="Free").click()
    wait_for(lambda: app.cameras.mode(next(iter(app.server.get_clients()))) == "Free")
    free = page.evaluate("() => window.__viserMutable.camera.position.toArray()")
    step_and_wait(app, page, 2)
    assert page.evaluate("() => window.__viserMutable.camera.position.toArray()") == pytest.approx(
        free, abs=1e-3
    )
    page.get_by_role("button", name="Chase").click()


def test_an_edit_shows_in_the_dropdown_and_picking_the_name_again_reloads_it(session):
    app, page = session
    dropdown = page.get_by_label("Scenario", exact=True)
    assert dropdown.input_value() == "paper_s1"
    page.get_by_role("button", name="Add obstacle").click()
    wait_for(lambda: len(app.runner.scenario.obstacles) == 4, what="the added obstacle")
    wait_for(lambda: dropdown.input_value() == "paper_s1 (edited)", what="the edit to show")
    page.get_by_role("button", name="Undo last edit").click()
    wait_for(lambda: len(app.runner.scenario.obstacles) == 3, what="the undo")
    page.get_by_role("button", name="Add obstacle").click()
    wait_for(lambda: len(app.runner.scenario.obstacles) == 4, what="the obstacle added again")
    choose(page, "Scenario", "paper_s1")
    wait_for(lambda: len(app.runner.scenario.obstacles) == 3, what="paper_s1 to reload")
    assert app.runner.scenario == load(DEFAULT_SCENARIO)
    wait_for(lambda: dropdown.input_value() == "paper_s1", what="the dropdown")


def test_download_writes_the_settings_and_loads_back_to_the_same_set_up(session, tmp_path):
    app, page = session
    assert page.evaluate(SLIDER_NEAR_LABEL, "w_psi")
    page.locator("[data-test-slider='w_psi']").focus()
    for _ in range(5):
        page.keyboard.press("ArrowRight")
    wait_for(lambda: app.runner.settings.weights.w_psi == 10.0**-1.5, what="w_psi")
    choose(page, "Mode", "constant")
    wait_for(lambda: app.runner.sim.mode == "constant", what="the constant mode")
    settings = app.runner.settings
    with page.expect_download(timeout=60000) as download:
        page.get_by_role("button", name="Download field (.toml)").click()
    path = tmp_path / "mine.toml"
    download.value.save_as(path)
    text = path.read_text()
    assert "polygon = [[385.0, 240.0], [405.0, 240.0], [405.0, 255.0], [385.0, 255.0]]" in text
    saved = load(path)
    assert dict(saved.planner)["mode"] == "constant"
    assert saved.planner_settings(WEB_PLANNER) == settings  # the web planner's base settings
    # Somewhere else: another scenario, the other mode, then the file is uploaded.
    choose(page, "Scenario", "paper_s2")
    choose(page, "Mode", "variable")
    wait_for(lambda: app.runner.sim.scenario.name == "paper_s2", what="paper_s2")
    wait_for(lambda: app.runner.sim.mode == "variable", what="the variable mode")
    page.set_input_files("input[type=file]", str(path))
    wait_for(lambda: app.runner.sim.scenario.name == "paper_s1", what="the upload to load")
    sim = app.runner.sim
    assert sim.mode == "constant" and sim.planner.settings == settings
    assert sim.scenario.obstacles == load(DEFAULT_SCENARIO).obstacles
    wait_for(lambda: page.get_by_label("Mode", exact=True).input_value() == "constant", what="Mode")
    assert page.get_by_label("Scenario", exact=True).input_value() == "paper_s1 (uploaded)"
    choose(page, "Scenario", "paper_s1")
    choose(page, "Mode", "variable")
    wait_for(lambda: app.runner.sim.mode == "variable", what="back to variable")


def test_the_timeline_scrubs_back_to_a_recorded_cycle_and_to_live(session):
    app, page = session
    step_and_wait(app, page, 3)
    records = app.runner.records()
    n = len(records)
    assert page.evaluate(SLIDER_NEAR_LABEL, "Replanning cycle")
    slider = page.locator("[data-test-slider='Replanning cycle']")
    wait_for(lambda: slider.get_attribute("aria-valuenow") == str(n), 60, "the slider at live")
    slider.focus()
    page.keyboard.press("ArrowLeft")
    page.keyboard.press("ArrowLeft")
    wait_for(lambda: app.runner.replaying == n - 2, 60, "record n - 2")
    shown = records[n - 2].states[0]
    page.wait_for_function(
        """(y) => { const m = window.__viserMutable; const t = m.nodeRefFromName['/truck'];
           t.updateMatrixWorld(true);
           return Math.abs(-t.getWorldPosition(t.position.clone()).x - y) < 0.5; }""",
        arg=shown.Y,
        timeout=60000,
    )
    page.get_by_text(f"replaying cycle {records[n - 2].index}").wait_for(timeout=30000)
    page.keyboard.press("End")
    wait_for(lambda: app.runner.replaying is None, 60, "live")
    page.get_by_text("live", exact=True).wait_for(timeout=30000)


def test_download_run_gives_the_files_agv_simulate_writes(session, tmp_path):
    app, page = session
    step_and_wait(app, page, 2)
    replans = len(app.runner.sim.trace.replans)
    rows = len(app.runner.sim.trace.rows)
    with page.expect_download(timeout=120000) as download:
        page.get_by_role("button", name="Download run (.zip)").click()
    path = tmp_path / "run.zip"
    download.value.save_as(path)
    mode = app.runner.sim.mode
    with zipfile.ZipFile(path) as archive:
        assert sorted(archive.namelist()) == sorted(
            [f"{mode}/trace.csv", f"{mode}/summary.json", "figures.png"]
        )
        summary = json.loads(archive.read(f"{mode}/summary.json"))
        trace = archive.read(f"{mode}/trace.csv").decode().splitlines()
        png = archive.read("figures.png")
    assert summary["scenario"] == "paper_s1" and summary["replans"] == replans
    assert summary["outcome"] == "running"
    assert len(trace) == rows + 1  # the header
    assert png.startswith(b"\x89PNG")


GHOST_SEGMENTS = """() => {
  const o = window.__viserMutable.nodeRefFromName['/baseline/path'];
  let n = -1;
  if (o) o.traverse(c => { if (c.geometry && c.geometry.attributes.instanceStart)
      n = c.geometry.attributes.instanceStart.count; });
  return n;
}"""


def test_keep_as_baseline_draws_the_run_as_a_ghost_in_later_runs(session):
    app, page = session
    step_and_wait(app, page, 2)
    page.get_by_role("button", name="Keep as baseline").click()
    wait_for(lambda: app.runner.baseline is not None, 60, "the baseline")
    segments = len(app.runner.baseline.path) - 1
    assert segments > 10
    page.get_by_role("button", name="Reset").click()
    wait_for(lambda: not app.runner.records(), 60, "the new run")
    page.wait_for_function(f"() => ({GHOST_SEGMENTS})() === {segments}", timeout=60000)
    page.get_by_text("(paper_s1, variable): running").first.wait_for(timeout=30000)  # readout


CHOSEN_COLOURS = """() => {
  const o = window.__viserMutable.nodeRefFromName['/trajectories/chosen'];
  const seen = new Set();
  if (o) o.traverse(c => {
    const a = c.geometry && c.geometry.attributes.instanceColorStart;
    if (a) for (let i = 0; i < a.count; i++) seen.add([a.getX(i), a.getY(i), a.getZ(i)].join());
  });
  return seen.size;
}"""


def test_why_this_plan_lists_the_candidates_and_colours_the_chosen_one_by_speed(session):
    app, page = session
    step_and_wait(app, page, 1)
    page.get_by_text("Why this plan", exact=True).click()
    plan = app.runner.view().frame.plan
    page.get_by_text(f"Replan at t = {app.runner.view().frame.t_start:.1f} s").wait_for(
        timeout=30000
    )
    if plan.chosen is not None:
        page.get_by_role("cell", name="chosen", exact=True).wait_for(timeout=30000)
    assert page.get_by_role("row").count() >= len(plan.candidates) + 1
    page.wait_for_function(f"() => ({CHOSEN_COLOURS})() > 3", timeout=60000)
    page.get_by_text("Why this plan", exact=True).click()


PRISM = """(name) => {
  const o = window.__viserMutable.nodeRefFromName[name];
  let mesh = null;
  o.traverse(c => { if (c.isMesh && !mesh) mesh = c; });
  mesh.geometry.computeBoundingBox();
  const b = mesh.geometry.boundingBox;
  const c = mesh.material.color;
  return {height: b.max.y - b.min.y, depth: b.max.z - b.min.z, width: b.max.x - b.min.x,
          hex: c.getHexString()};  // sRGB, as the server sent it
}"""


def test_obstacles_are_walls_in_a_colour_of_their_own(session):
    _, page = session
    prism = page.evaluate(PRISM, "/obstacles/o0/prism")
    # three.js is Y-up, but a mesh's own geometry keeps the scene's axes: z is up.
    assert prism["depth"] == pytest.approx(4.0, abs=0.01)
    shown = [int(prism["hex"][i : i + 2], 16) for i in (0, 2, 4)]
    expected = list(style.OBSTACLE)
    assert shown == pytest.approx(expected, abs=2)
    assert expected not in [list(c) for c, _ in style.REGION_STYLE.values()]


def test_a_clicked_obstacle_grows_with_the_button(session):
    app, page = session
    page.set_viewport_size({"width": 1400, "height": 600})  # the field left of the panel
    page.get_by_role("button", name="Top view").click()
    page.wait_for_function(f"() => ({CAMERA})().height > 150", timeout=60000)
    next_frames(page, 3)
    x, y = page.evaluate(PROJECT, ["/obstacles/o0", 0.0, 0.0])
    panel = page.get_by_text("Replanning cycle").bounding_box()
    assert x < panel["x"] - 20, (x, panel)
    page.mouse.click(x, y)
    page.get_by_text("Selected obstacle: 0").wait_for(timeout=60000)
    before = app.runner.scenario.world().obstacles[0].area
    page.get_by_role("button", name="Grow").click()
    wait_for(
        lambda: app.runner.scenario.world().obstacles[0].area == pytest.approx(before * 1.5625),
        60,
        "the obstacle to grow",
    )
    page.get_by_role("button", name="Undo last edit").click()
    wait_for(lambda: app.runner.scenario == load(DEFAULT_SCENARIO), 60, "the undo")
    page.get_by_role("button", name="Chase").click()
    page.set_viewport_size({"width": 800, "height": 600})


def _clear_point(plan, k: int) -> tuple[float, float]:
    """The point of candidate k's trajectory farthest from every other candidate's, where a
    click reaches its band and no other."""
    mine = plan.candidates[k].trajectory
    others = [
        np.column_stack([c.trajectory.x, c.trajectory.y])
        for i, c in enumerate(plan.candidates)
        if i != k and c.trajectory is not None
    ]
    points = np.column_stack([mine.x, mine.y])[len(mine.x) // 4 :]
    if not others:
        return tuple(points[len(points) // 2])
    gap = [min(np.min(np.hypot(*(o - p).T)) for o in others) for p in points]
    return tuple(points[int(np.argmax(gap))])


def test_clicking_a_candidate_shows_its_cost_terms_in_the_why_panel(session):
    app, page = session
    step_and_wait(app, page, 1)
    page.set_viewport_size({"width": 1400, "height": 600})  # the field left of the panel
    page.get_by_role("button", name="Top view").click()
    page.wait_for_function(f"() => ({CAMERA})().height > 150", timeout=60000)
    page.get_by_text("Why this plan", exact=True).click()
    view = app.runner.view()
    plan = view.frame.plan
    k = plan.chosen if plan.chosen is not None else 0
    name = f"/trajectories/pick/c{k}"
    page.wait_for_function("(n) => n in window.__viserMutable.nodeRefFromName", arg=name)
    next_frames(page, 3)
    x, y = page.evaluate(PROJECT, [name, *_clear_point(plan, k)])
    page.mouse.click(x, y)
    sequence = "-".join(map(str, plan.candidates[k].sequence))
    page.get_by_text(f"Clicked candidate {sequence}").wait_for(timeout=60000)
    for term in ("goal distance w_goal s_T/s_0", "lift-off w_I1 I1", "sum: J"):
        page.get_by_role("cell", name=term, exact=True).wait_for(timeout=30000)
    page.get_by_text(f"cycle {view.record.index}, replan at t = {view.frame.t_start:.1f} s")
    page.wait_for_function("() => '/why/clicked' in window.__viserMutable.nodeRefFromName")
    page.get_by_text("Why this plan", exact=True).click()
    page.get_by_role("button", name="Chase").click()
    page.set_viewport_size({"width": 800, "height": 600})


def test_space_plays_and_pauses_s_steps_and_r_resets(session):
    app, page = session
    page.get_by_text("Space", exact=True).wait_for(timeout=30000)  # the Run folder lists them
    page.evaluate("() => document.activeElement && document.activeElement.blur()")
    cycle = app.runner.view().cycle
    page.keyboard.press("s")
    wait_for(lambda: app.runner.view().cycle == cycle + 1, 120, "S to step")
    # With a button focused (as after a click on it) Space is the shortcut, not that button.
    page.get_by_role("button", name="Pause", exact=True).focus()
    page.keyboard.press("Space")
    wait_for(
        lambda: app.runner.playing and app.runner.view().cycle >= cycle + 3, 60, "Space to play"
    )
    page.keyboard.press("Space")
    wait_for(lambda: not app.runner.playing, 30, "Space to pause")
    # A key typed into a text field is the field's.
    page.evaluate(
        "() => { const i = document.createElement('input'); i.id = 'typing';"
        " document.body.appendChild(i); }"
    )
    page.locator("#typing").focus()
    page.keyboard.press("r")
    page.keyboard.press("s")
    page.locator("#typing").evaluate("i => { i.blur(); i.remove(); }")
    assert page.evaluate("() => document.activeElement === document.body")
    page.keyboard.press("r")
    wait_for(lambda: not app.runner.records(), 60, "R to reset")
    assert app.runner.view().cycle == 0  # the s typed into the field stepped nothing
    page.keyboard.press("Control+k")  # viser's command palette lists them
    page.get_by_text("Play / Pause", exact=True).wait_for(timeout=30000)
    page.keyboard.press("Escape")
