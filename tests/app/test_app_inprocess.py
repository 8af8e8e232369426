"""The web planner in-process: a real viser server on a free port, no browser."""

import math
import time
from dataclasses import replace

import pytest

from agv_core.sim.scenario import load
from app.catalogue import DEFAULT_SCENARIO
from app.panel import WEIGHT_SLIDERS
from app.refusal import RefusedError
from app.server import PlannerApp


def wait_for(condition, timeout: float = 30.0, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return
        time.sleep(0.02)
    raise AssertionError(f"timed out waiting for {what}")


def test_every_slider_reaches_the_planner(app):
    for w in WEIGHT_SLIDERS:
        handle = app.panel.weights[w.name]
        target = round((w.low + w.high) / 2 + 0.3, 1)
        handle.value = target
        wait_for(
            lambda w=w, target=target: math.isclose(
                getattr(app.runner.settings.weights, w.name), 10.0**target, rel_tol=1e-9
            ),
            what=f"{w.name} in the planner",
        )
    app.panel.U_threshold.value = 12.5
    wait_for(lambda: app.runner.settings.U_threshold == 12.5, what="U_threshold")


def test_moving_one_slider_leaves_every_other_setting_exact(app):
    before = app.runner.settings
    app.panel.weights["w_psi"].value = -1.5
    wait_for(lambda: app.runner.settings.weights.w_psi == 10.0**-1.5, what="w_psi")
    after = app.runner.settings
    # w_t = 0.05 shows as -1.3 on its slider, which is 0.0501: it must stay 0.05.
    assert replace(after.weights, w_psi=before.weights.w_psi) == before.weights
    assert after.U_threshold == before.U_threshold


def test_the_readout_names_the_budget(app):
    wait_for(lambda: "**budget** work" in app.panel.readout.content, what="the readout")
    wall = PlannerApp(load(DEFAULT_SCENARIO), port=0, budget="wall")
    try:
        assert wall.runner.settings.budget == "wall"
        wall.draw()
        assert "**budget** wall" in wall.panel.readout.content
    finally:
        wall.server.stop()


def test_a_drag_handler_call_moves_the_obstacle_in_the_world(app):
    before = app.runner.sim.world.obstacles[0].centroid
    gizmo = app.scene.obstacles[0][0]
    x, y, z = gizmo.position
    gizmo.position = (x + 7.0, y - 3.0, z)
    app.scene.drop(0)
    wait_for(lambda: app.runner.sim.world.obstacles[0].centroid.x == pytest.approx(before.x + 7.0))
    after = app.runner.sim.world.obstacles[0].centroid
    assert after.y == pytest.approx(before.y - 3.0)
    assert app.runner.sim.world.obstacles[0].area == pytest.approx(
        load(DEFAULT_SCENARIO).world().obstacles[0].area
    )


def test_reset_restores_the_scenario(app):
    app.runner.play()
    wait_for(lambda: app.runner.view().t > 1.0, 60, "the truck to drive")
    app.runner.reset()
    start = load(DEFAULT_SCENARIO).start
    wait_for(lambda: app.runner.view().t == 0.0, what="the reset")
    state = app.runner.view().state
    assert (state.front_x, state.front_y) == pytest.approx((start.x, start.y), abs=1e-6)
    assert state.u == pytest.approx(start.speed)
    assert not app.runner.playing


def test_a_bad_upload_notifies_and_changes_nothing(app):
    before = app.runner.scenario
    notes = []
    ok = app.upload("bad.toml", b"[start]\nx = nan\n", lambda *n: notes.append(n))
    assert not ok
    assert notes and notes[0][0] == "Scenario refused" and "bad.toml" in notes[0][1]
    assert app.runner.scenario is before
    ok = app.upload("binary.toml", b"\xff\xfe\x00", lambda *n: notes.append(n))
    assert not ok and app.runner.scenario is before


def test_an_obstacle_dropped_on_the_truck_is_refused_and_the_run_goes_on(app):
    # Away from the start: there the scenario loader refuses it already.
    app.runner.play()
    wait_for(lambda: app.runner.view().state.front_y > 130.0, 60, "the truck to drive 30 m")
    app.runner.pause()
    paused: list = []  # the plant's state once the runner is idle (it runs ahead of the view)
    app.runner.post(lambda sim: paused.append(sim.plant.state))
    wait_for(lambda: paused, what="the runner to pause")
    before = app.runner.scenario
    for state in (paused[0], app.runner.view().state):  # simulated ahead, and as shown
        gizmo = app.scene.obstacles[0][0]
        x0, y0 = app.scene.origins[0]
        x, y, z = gizmo.position
        gizmo.position = (x + state.front_x - x0, y + state.front_y - y0 - 1.0, z)
        with pytest.raises(RefusedError, match="on the truck"):
            app.scene.drop(0)
        assert app.runner.scenario is before
        assert tuple(gizmo.position) == (x, y, z)  # put back
    for _ in range(3):
        app.runner.step()
    wait_for(lambda: app.runner.view().cycle >= 3, 60, "the run to go on")
    assert app.runner.sim.outcome == "running" and app.runner._thread.is_alive()


def test_undo_takes_back_the_last_edits_in_turn(app):
    default = load(DEFAULT_SCENARIO)
    app.editor.add()
    added = app.runner.scenario.obstacles[-1].polygon()
    assert len(app.runner.scenario.obstacles) == 4
    assert not any(o.intersects(added.buffer(3.0)) for o in default.world().obstacles)
    gizmo = app.scene.obstacles[0][0]
    wait_for(lambda: len(app.scene.obstacles) == 4, what="the added obstacle drawn")
    gizmo = app.scene.obstacles[0][0]
    x, y, z = gizmo.position
    gizmo.position = (x + 7.0, y, z)
    app.scene.drop(0)
    assert app.runner.scenario.obstacles[0] != default.obstacles[0]
    app.editor.undo()
    assert app.runner.scenario.obstacles[0] == default.obstacles[0]
    assert len(app.runner.scenario.obstacles) == 4
    app.editor.undo()
    assert app.runner.scenario == default
    with pytest.raises(RefusedError, match="no edit to undo"):
        app.editor.undo()
    wait_for(lambda: len(app.runner.sim.world.obstacles) == 3, what="the planner's field")


def test_a_selected_obstacle_grows_and_shrinks_about_its_centroid(app):
    default = load(DEFAULT_SCENARIO)
    with pytest.raises(RefusedError, match="click an obstacle first"):
        app.editor.resize(grow=True)
    app.editor.select(default.obstacles[0])
    app.editor.resize(grow=True)
    grown = app.runner.scenario.world().obstacles[0]
    before = default.world().obstacles[0]
    assert grown.area == pytest.approx(before.area * 1.25**2)
    assert (grown.centroid.x, grown.centroid.y) == pytest.approx(
        (before.centroid.x, before.centroid.y)
    )
    app.editor.select(default.obstacles[1])  # a circle: its radius
    app.editor.resize(grow=False)
    assert app.runner.scenario.obstacles[1].radius == pytest.approx(10.0 / 1.25, abs=1e-3)
    app.editor.undo()
    app.editor.undo()
    assert app.runner.scenario == default


def test_a_deleted_obstacle_comes_back_with_undo_and_the_panel_names_the_selection(app):
    default = load(DEFAULT_SCENARIO)
    app.editor.select(default.obstacles[2])
    assert app.panel.selected.content == "Selected obstacle: 2"
    app.editor.delete()
    assert app.runner.scenario.obstacles == default.obstacles[:2]
    assert app.panel.selected.content == "Selected obstacle: none (click one)"
    with pytest.raises(RefusedError, match="click an obstacle first"):
        app.editor.delete()
    wait_for(lambda: len(app.runner.sim.world.obstacles) == 2, what="the planner's field")
    app.editor.undo()
    assert app.runner.scenario == default
    wait_for(lambda: len(app.runner.sim.world.obstacles) == 3, what="the planner's field")


def test_an_obstacle_changed_since_it_was_selected_is_not_resized(app):
    default = load(DEFAULT_SCENARIO)
    app.editor.select(default.obstacles[0])
    app.editor.move(default.obstacles[0], (7.0, 0.0), 0.0)
    moved = app.runner.scenario
    with pytest.raises(RefusedError, match="has changed; click it again") as refused:
        app.editor.resize(grow=True)
    assert refused.value.title == "Resize refused"
    assert app.runner.scenario is moved
    with pytest.raises(RefusedError, match="has changed; click it again") as refused:
        app.editor.delete()
    assert refused.value.title == "Delete refused" and app.editor.selected is None
    assert app.runner.scenario is moved
    app.editor.select(default.obstacles[0])  # as drawn before the move: not in the field now
    assert app.editor.selected is None
