"""The planner as a teaching and what-if tool, in Chromium: the legend, the sliders' tooltips,
the ray and edit choices, the camera, the scenarios, the timeline and the edits.

Software WebGL renders a few frames a second, so the page is small and every wait is on a
condition, never a fixed sleep.
"""

import io
import json
import zipfile

import matplotlib.image
import numpy as np
import pytest
from playwright.sync_api import sync_playwright

from agv_core.planning.settings import Weights
from agv_core.sim.scenario import load
from agv_core.vehicle.params import VehicleParams
from app import style
from app.catalogue import DEFAULT_SCENARIO
from app.headless import launch, next_frames, open_planner
from app.legend import WEIGHT_MEANINGS, legend_entries
from app.panel import WEIGHT_SLIDERS
from app.runner import WEB_PLANNER
from app.server import PlannerApp
from tests.app.small_fields import SHORT, WALL_AHEAD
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
        "sub-region outline",
        "chosen trajectory, by planned speed",
        "failed candidates",
        "ghost: the baseline run's path",
    ):
        assert needed in names
    page.get_by_text("Legend", exact=True).click()  # fold it again for the other tests


def slider_tooltips() -> dict[str, tuple[str, ...]]:
    """For every slider of the panel (the label it is found by): what its tooltip must say."""
    tips = {
        "Playback speed": ("Simulated seconds per wall-clock second", "Default 1"),
        "Replanning cycle": ("recorded replanning cycle", "the right end is live"),
        "U_threshold": ("U_T <= U_threshold", "Eq. 11", "Default"),
    }
    for w in WEIGHT_SLIDERS:
        meaning, equation = WEIGHT_MEANINGS[w.name]
        tips[w.name] = (meaning, equation, f"Default {getattr(Weights(), w.name):g}")
    return tips


def test_every_slider_shows_a_tooltip_of_what_it_sets(session):
    _, page = session
    assert slider_tooltips()["w_goal"][1:] == ("Eq. (26), (27)", "Default 1")  # the paper's
    for label, needed in slider_tooltips().items():
        assert page.evaluate(SLIDER_NEAR_LABEL, label), label
        slider = page.locator(f"[data-test-slider='{label}']")
        slider.scroll_into_view_if_needed()
        slider.hover()
        tooltip = page.get_by_role("tooltip")
        tooltip.wait_for(state="visible", timeout=30000)
        text = tooltip.inner_text()
        for part in needed:
            assert part in text, (label, part, text)
        page.mouse.move(1, 1)
        tooltip.wait_for(state="hidden", timeout=30000)
    assert page.locator("[role=slider]").count() == len(slider_tooltips())  # none left out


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


HIT_DOTS = """() => {
  const o = window.__viserMutable.nodeRefFromName['/lidar/hits'];
  const out = {n: -1, below: 0, red: 0};
  if (o) o.traverse(c => {
    const p = c.geometry && c.geometry.attributes.position;
    if (!p || !c.isPoints) return;
    out.n = p.count;
    for (let i = 0; i < p.count; i++) if (p.getZ(i) < 0) out.below++;
  });
  return out;
}"""
RAY_COLOURS = """() => {
  const o = window.__viserMutable.nodeRefFromName['/lidar/rays'];
  const seen = new Set();
  if (o) o.traverse(c => {
    const a = c.geometry && c.geometry.attributes.instanceColorStart;
    if (a) for (let i = 0; i < a.count; i++)
      seen.add([a.getX(i), a.getY(i), a.getZ(i)].map(v => Math.round(v * 255)).join());
  });
  return [...seen];
}"""


def test_rays_show_some_by_default_and_all_hits_or_none_on_request(session):
    app, page = session
    for _ in range(8):  # the walls ahead come in range after a few cycles
        if app.runner.view().frame.scan.hit.sum() >= 2:
            break
        step_and_wait(app, page)
    scan = app.runner.view().frame.scan
    n, hits = len(scan.angles), int(scan.hit.sum())
    assert 2 <= hits < n
    some = len(range(0, n, 8))
    page.wait_for_function(f"() => ({RAY_COUNT})() === {some}", timeout=60000)
    # some: a dot at every hit, the rays that hit among the decimated ones too
    dots = f"() => {{ const d = ({HIT_DOTS})(); return d.n === {hits} && d.below === 0; }}"
    page.wait_for_function(dots, timeout=60000)
    choose(page, "LIDAR rays", "all")
    page.wait_for_function(f"() => ({RAY_COUNT})() === {n}", timeout=60000)
    assert sorted(page.evaluate(RAY_COLOURS)) == sorted(
        ",".join(map(str, c)) for c in (style.RAY_HIT, style.RAY_MISS)
    )
    choose(page, "LIDAR rays", "hits")
    page.wait_for_function(f"() => ({RAY_COUNT})() === {hits}", timeout=60000)
    assert page.evaluate(RAY_COLOURS) == [",".join(map(str, style.RAY_HIT))]  # hits only
    page.wait_for_function(dots, timeout=60000)
    choose(page, "LIDAR rays", "off")
    page.wait_for_function(f"() => ({RAY_COUNT})() === 1", timeout=60000)  # one empty segment
    page.wait_for_function(f"() => ({HIT_DOTS})().below === 1", timeout=60000)  # none shown
    assert app.scene.rays.points.shape[0] == 1 and not app.scene.rays.points.any()
    choose(page, "LIDAR rays", "some")
    page.wait_for_function(f"() => ({RAY_COUNT})() === {some}", timeout=60000)


GIZMO_SPAN = """(name) => {
  const o = window.__viserMutable.nodeRefFromName[name];
  o.updateMatrixWorld(true);
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  o.traverse(c => {
    if (c.type !== 'Line2') return;
    for (const a of [c.geometry.attributes.instanceStart, c.geometry.attributes.instanceEnd])
      for (let i = 0; i < a.count; i++) {
        const v = c.localToWorld(o.position.clone().set(a.getX(i), a.getY(i), a.getZ(i)));
        v.toArray().forEach((x, k) => { lo[k] = Math.min(lo[k], x); hi[k] = Math.max(hi[k], x); });
      }
  });
  return Math.max(...hi.map((h, k) => h - lo[k]));
}"""  # [m] the largest extent of a gizmo's handles in the world


def test_gizmos_show_only_in_the_edit_field_mode(session):
    app, page = session
    assert page.evaluate(GIZMO_LINES, "/obstacles/o0") == 0
    assert page.evaluate("() => '/obstacles/o0/prism' in window.__viserMutable.nodeRefFromName")
    choose(page, "Edit field", "move")
    page.wait_for_function(GIZMO_SHOWN, arg="/obstacles/o0", timeout=60000)
    moving = page.evaluate(GIZMO_LINES, "/obstacles/o0")
    # Larger than the truck is long, so that its arrows and square read in Top view, where
    # the field is hundreds of metres wide; viser's default gizmo (scale 1) spans under a metre.
    assert page.evaluate(GIZMO_SPAN, "/obstacles/o0") > VehicleParams().length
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


HAS = "(name) => name in window.__viserMutable.nodeRefFromName"
AHEAD_OF_TRUCK = """(name) => {
  const m = window.__viserMutable.nodeRefFromName;
  const o = m[name].position, t = m['/truck'].position, q = m['/truck'].quaternion;
  const yaw = Math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z));
  const dx = o.x - t.x, dy = o.y - t.y;  // a node's own position is in the scene's axes
  return [dx * Math.cos(yaw) + dy * Math.sin(yaw), dx * Math.sin(yaw) - dy * Math.cos(yaw)];
}"""  # (ahead, to the right) of the truck's heading [m]


def test_an_edit_shows_in_the_dropdown_and_picking_the_name_again_reloads_it(session):
    app, page = session
    dropdown = page.get_by_label("Scenario", exact=True)
    assert dropdown.input_value() == "paper_s1"
    page.get_by_role("button", name="Add obstacle").click()
    wait_for(lambda: len(app.runner.scenario.obstacles) == 4, what="the added obstacle")
    wait_for(lambda: dropdown.input_value() == "paper_s1 (edited)", what="the edit to show")
    # Where the page draws it: ahead of the truck as the page draws that, in free space.
    page.wait_for_function(HAS, arg="/obstacles/o3/prism", timeout=60000)
    # The truck may still be drawn where an earlier step left it: wait for its current pose.
    page.wait_for_function(
        f"(n) => {{ const [a, r] = ({AHEAD_OF_TRUCK})(n);"
        " return a >= 40.0 && a <= 110.0 && Math.abs(r) <= 20.0; }",
        arg="/obstacles/o3",
        timeout=60000,
    )
    ahead, right = page.evaluate(AHEAD_OF_TRUCK, "/obstacles/o3")
    assert 40.0 <= ahead <= 110.0 and abs(right) <= 20.0  # the truck is about 5 m long
    added = app.runner.scenario.obstacles[3].polygon()
    for other in app.runner.scenario.obstacles[:3]:
        assert added.distance(other.polygon()) >= 3.0  # clear of every other one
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
    width = page.evaluate(PRISM, "/obstacles/o0/prism")["width"]
    page.get_by_role("button", name="Grow").click()
    wait_for(
        lambda: app.runner.scenario.world().obstacles[0].area == pytest.approx(before * 1.5625),
        60,
        "the obstacle to grow",
    )
    page.wait_for_function(
        f"() => ({PRISM})('/obstacles/o0/prism').width > {width} * 1.2", timeout=60000
    )
    grown = page.evaluate(PRISM, "/obstacles/o0/prism")["width"]
    page.get_by_role("button", name="Undo last edit").click()
    wait_for(lambda: app.runner.scenario == load(DEFAULT_SCENARIO), 60, "the undo")
    # Grown on and on, o0 (140 m ahead of the start) reaches the truck: that edit is refused
    # with a notification in the page, and the field stays as it was.
    page.get_by_text("Selected obstacle: none").wait_for(timeout=60000)
    # The undo took the grown one away: select o0 again once the page draws it as it was
    # (a click on the grown one, still drawn, selects nothing).
    page.wait_for_function(
        f"() => {{ try {{ return ({PRISM})('/obstacles/o0/prism').width"
        f" < {grown} - 0.1; }} catch (e) {{ return false; }} }}",
        timeout=60000,
    )
    next_frames(page, 3)
    page.mouse.click(x, y)
    page.get_by_text("Selected obstacle: 0").wait_for(timeout=60000)
    refused = page.locator(".mantine-Notification-root", has_text="Resize refused")
    for _ in range(25):  # 1.25 ** 25: far more than o0 needs to reach the truck
        area = app.runner.scenario.world().obstacles[0].area
        page.get_by_role("button", name="Grow").click()
        wait_for(
            lambda a=area: (
                refused.count() > 0 or app.runner.scenario.world().obstacles[0].area > a * 1.5
            ),
            60,
            "a grow or its refusal",
        )
        if refused.count():
            break
    refused.first.wait_for(state="visible", timeout=30000)
    assert "truck" in refused.first.inner_text()  # why: on the truck
    assert app.runner.scenario.world().obstacles[0].area == pytest.approx(area)
    choose(page, "Scenario", "paper_s1")  # as loaded
    wait_for(lambda: app.runner.scenario == load(DEFAULT_SCENARIO), 60, "paper_s1 to reload")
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
    page.get_by_text(
        f"cycle {view.record.index}, replan at t = {view.frame.t_start:.1f} s"
    ).first.wait_for(timeout=30000)
    c = plan.candidates[k]
    solve = f"IPOPT {c.status}, {c.iterations} iterations, {c.solve_time_s * 1e3:.0f} ms"
    page.get_by_text(solve).first.wait_for(timeout=30000)  # its status and solve time
    assert c.iterations > 0 and c.solve_time_s > 0.0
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


TIMELINE_MARKS = """() => {
  const s = document.querySelector("[data-test-slider='Replanning cycle']");
  let e = s;
  while (e && !e.querySelector('[class*=markLabel]')) e = e.parentElement;
  return e ? [...e.querySelectorAll('[class*=markLabel]')].map(m => m.textContent) : [];
}"""


def upload(app, page, tmp_path, name: str, text: str) -> None:
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    page.set_input_files("input[type=file]", str(path))
    wait_for(lambda: app.runner.sim.scenario.name == name, 60, f"{name} to load")


def test_an_event_is_marked_on_the_timeline_and_pauses_with_a_notification(session, tmp_path):
    app, page = session
    upload(app, page, tmp_path, "wall_ahead", WALL_AHEAD)
    assert page.get_by_label("Pause on events").is_checked()  # on by default
    page.get_by_role("button", name="Play", exact=True).click()
    paused = page.locator(".mantine-Notification-root", has_text="Paused")
    paused.first.wait_for(state="visible", timeout=60000)
    text = paused.first.inner_text()
    assert "fallback at t = 0.0 s (cycle 0, marked on the Timeline)" in text, text
    assert not app.runner.playing
    for _ in range(10):  # Play goes on, to the next event, until the run ends
        if app.runner.sim.outcome != "running":
            break
        announced = app._announced
        page.get_by_role("button", name="Play", exact=True).click()
        # The click reaches the server a little later: wait for the next event's pause.
        wait_for(
            lambda a=announced: app._announced > a and not app.runner.playing,
            120,
            "the next pause",
        )
    assert app.runner.sim.outcome == "collision"
    n = len(app.runner.records())
    assert page.evaluate(SLIDER_NEAR_LABEL, "Replanning cycle")
    page.wait_for_function(f"() => ({TIMELINE_MARKS})().length === {n}", timeout=60000)
    assert page.evaluate(TIMELINE_MARKS) == ["F"] * (n - 1) + ["C"]  # every cycle fell back
    page.get_by_text("collision at t = ").first.wait_for(timeout=30000)  # the note lists it
    choose(page, "Scenario", "paper_s1")
    wait_for(lambda: app.runner.sim.scenario.name == "paper_s1", 60, "paper_s1")


WHEELS = """() => {
  const m = window.__viserMutable.nodeRefFromName;
  return ['wheel_fl', 'wheel_rl'].map(w => m['/truck/' + w].quaternion.toArray());
}"""  # three.js (x, y, z, w), each wheel's turn in the truck's own (scene) axes


def _rotate(q, v) -> np.ndarray:
    """``v`` turned by the unit quaternion ``q`` = (x, y, z, w)."""
    x, y, z, w = q
    u = np.array([x, y, z])
    return 2 * np.dot(u, v) * u + (w * w - np.dot(u, u)) * np.asarray(v) + 2 * w * np.cross(u, v)


def wheels_as_shown(app, page) -> list:
    """The front-left and rear-left wheels' turns once the page shows what the server sent for
    the present the runner shows."""

    def sent() -> list:  # read each time: the draw thread may draw once more after a pause
        return [np.roll(app.scene.truck.frames[w].wxyz, -1) for w in ("wheel_fl", "wheel_rl")]

    shown: list = []

    def same() -> bool:
        drawn = app.scene.truck.shown_t == app.runner.view().t
        expected = sent()
        shown[:] = page.evaluate(WHEELS)
        return drawn and np.allclose(shown, expected, atol=1e-5) and np.allclose(sent(), expected)

    wait_for(same, 60, "the wheels drawn")
    return list(shown)


PLOT_COLOURS = {"U": (255, 0, 0), "baseline": style.GHOST, "planned": (255, 120, 0)}


def speed_plot_pixels(page) -> dict[str, int]:
    """How many pixels of the speed plot's canvas show each line's colour, and how many dark
    pixels (text) its axis-label margins hold: left of the y ticks and under the x ticks."""
    plot = page.locator(".uplot", has_text="Speed")
    canvas = plot.locator("canvas")
    image = matplotlib.image.imread(io.BytesIO(canvas.screenshot()), format="png")[..., :3]
    counts = {
        name: int(np.sum(np.all(np.abs(image * 255 - colour) < 40, axis=-1)))
        for name, colour in PLOT_COLOURS.items()
    }
    box, over = canvas.bounding_box(), plot.locator(".u-over").bounding_box()
    left = int(over["x"] - box["x"]) - 50  # the y axis' ticks are 50 px wide
    below = int(over["y"] + over["height"] - box["y"]) + 50
    dark = np.all(image < 0.5, axis=-1)
    counts["y label"] = int(dark[:, : max(left, 0)].sum())
    counts["x label"] = int(dark[below:, :].sum())
    return counts


def play_until(app, condition, what: str) -> None:
    app.runner.play()
    wait_for(condition, 120, what)
    app.runner.pause()
    wait_for(lambda: not app.runner.playing, 30, "the pause")


def test_wheels_steer_and_spin_and_a_baseline_is_compared_in_the_plot_and_readout(
    session, tmp_path
):
    app, page = session
    upload(app, page, tmp_path, "short", SHORT)
    page.get_by_role("button", name="Clear baseline").click()  # an earlier test's, kept
    wait_for(lambda: app.runner.view().baseline is None, 60, "no baseline")
    # Playing, the truck steers left towards the goal and its wheels spin.
    play_until(app, lambda: abs(app.runner.view().state.delta) > np.radians(0.8), "a steer")
    front, rear = wheels_as_shown(app, page)
    delta = app.runner.view().state.delta
    axle = _rotate(front, [0.0, 1.0, 0.0])  # a wheel's axle is its y axis
    assert np.arctan2(-axle[0], axle[1]) == pytest.approx(delta, abs=1e-4)  # steered by delta
    assert _rotate(rear, [0.0, 1.0, 0.0]) == pytest.approx([0.0, 1.0, 0.0], abs=1e-6)
    play_until(app, lambda: app.runner.view().t > 1.5, "more driving")
    # With no baseline yet, the speed plot shows this run's speed and the chosen plan's ahead
    # of the present, with labelled axes.
    wait_for(
        lambda: all(n > 20 for name, n in speed_plot_pixels(page).items() if name != "baseline"),
        60,
        "the speed lines",
    )
    _, rear_later = wheels_as_shown(app, page)
    assert _rotate(rear_later, [0.0, 1.0, 0.0]) == pytest.approx([0.0, 1.0, 0.0], abs=1e-6)
    assert not np.allclose(rear_later, rear, atol=1e-3)  # spun about its axle (rear: no steer)
    play_until(app, lambda: app.runner.sim.outcome != "running", "the goal")
    assert app.runner.sim.outcome == "reached"
    page.get_by_role("button", name="Keep as baseline").click()
    wait_for(lambda: app.runner.baseline is not None, 60, "the baseline")
    kept = app.runner.baseline.time_to_goal
    assert 2.0 < kept < 4.5  # about 65 m at 20 m/s
    page.get_by_role("button", name="Reset").click()
    wait_for(lambda: not app.runner.records(), 60, "the new run")
    # Mid-run the speed plot shows the baseline's speed (the same run: drawn over this run's)
    # and the chosen plan's ahead of the present.
    play_until(app, lambda: app.runner.view().t > 1.0, "half the run")
    wait_for(
        lambda: all(speed_plot_pixels(page)[name] > 20 for name in ("baseline", "planned")),
        60,
        "the baseline and plan lines",
    )
    for label in ("t [s]", "U [m/s]", "baseline U [m/s]", "planned U [m/s]"):
        page.get_by_text(label, exact=True).first.wait_for(timeout=30000)  # in its legend
    # until the display has caught up with the planner (it shows the present in real time)
    play_until(app, lambda: app.runner.view().outcome != "running", "the goal again")
    # The same field, mode and settings under the work budget: the same run, to the step.
    page.get_by_text(
        f"reached the goal at {kept:.1f} s; this run {kept:.1f} s (+0.0 s)"
    ).first.wait_for(timeout=60000)
    choose(page, "Scenario", "paper_s1")
    wait_for(lambda: app.runner.sim.scenario.name == "paper_s1", 60, "paper_s1")
