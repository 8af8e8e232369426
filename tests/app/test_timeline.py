"""The runner's recorded history of replanning cycles and the Timeline built on it, in-process."""

from dataclasses import replace

import numpy as np
import pytest

from agv_core.sim.closed_loop import Simulation
from agv_core.sim.scenario import load
from app.catalogue import DEFAULT_SCENARIO
from app.panel import baseline_line
from app.timeline import MAX_RECORDS, STATES_EVERY, Baseline, Record, events_of
from tests.app.small_fields import WALL_AHEAD
from tests.app.test_app_inprocess import wait_for


def steps(app, n: int) -> float:
    """Step ``n`` replanning cycles; the shown time once the paused runner has shown them."""
    for _ in range(n):
        cycle = app.runner.view().cycle
        app.runner.step()
        wait_for(lambda c=cycle: app.runner.view().cycle > c, 120, "a replan")
    return app.runner.view().t


def test_every_cycle_is_recorded_and_can_be_shown_again(app):
    steps(app, 3)
    records = app.runner.records()
    assert [r.index for r in records] == [0, 1, 2]
    assert [r.t for r in records] == pytest.approx([0.0, 0.5, 1.0])
    assert all(len(r.states) == 25 // STATES_EVERY for r in records)  # 0.5 s of 0.02 s steps
    live = app.runner.view()
    app.runner.show_record(1)
    shown = app.runner.view()
    assert shown.replay and not shown.playing
    assert shown.t == pytest.approx(0.5) and shown.frame is records[1].frame
    assert shown.pose[:2] == (records[1].states[0].X, records[1].states[0].Y)
    first = records[1].states[0]
    assert shown.path[0] == live.path[0] and shown.path[-1] == (first.front_x, first.front_y)
    assert shown.history[-1] == first and shown.history[0] == records[0].states[0]
    # the draw thread draws the recorded cycle (a tick that took the live view before
    # show_record draws that first)
    wait_for(
        lambda: app.scene._drawn_cycle == (app.runner.run, 1, True), what="the recorded cycle drawn"
    )
    wait_for(lambda: "replaying" in app.panel.timeline_note.content, what="the replay note")
    with pytest.raises(ValueError):
        app.runner.show_record(3)
    app.runner.show_record(None)
    assert not app.runner.view().replay and app.runner.view().t == live.t


def test_the_slider_shows_a_record_and_refuses_what_is_not_recorded(app):
    steps(app, 2)
    app.draw()
    assert app.panel.timeline.max == 2 and app.panel.timeline.value == 2
    app.panel.timeline.value = 0
    wait_for(lambda: app.runner.replaying == 0, what="record 0")
    app.panel.timeline.value = 2  # the right end: live
    wait_for(lambda: app.runner.replaying is None, what="live")
    app.panel.timeline.value = 7  # not offered: put back
    assert app.panel.timeline.value == 2 and app.runner.replaying is None


def test_the_history_is_bounded_and_starts_over_with_the_run(app):
    assert app.runner._records.maxlen == MAX_RECORDS
    steps(app, 2)
    app.runner.reset()
    wait_for(lambda: not app.runner.records(), what="the records to start over")
    app.runner.step()
    wait_for(lambda: len(app.runner.records()) == 1, 60, "the first record of the new run")


def test_a_new_run_draws_its_cycles_though_the_old_one_had_as_many(app):
    steps(app, 1)
    old = app.runner.run
    app.draw()
    assert app.scene._picked_of == (old, 0)
    app.runner.reset()
    wait_for(lambda: app.runner.run == old + 1, what="the new run")
    steps(app, 1)  # cycle 1 again, of the new run: its scan, candidates and their click bands
    app.draw()
    new = app.runner.records()[0]
    assert app.scene._drawn_cycle == (old + 1, 1, False)
    assert app.scene._picked_of == (old + 1, 0)  # a click names this run's cycle 0
    assert app.runner.record_of(old + 1, 0) is new


def test_events_are_read_from_the_cycle():
    sim = Simulation(load(DEFAULT_SCENARIO))
    states = []
    frame = sim.cycle(on_step=states.append)
    assert events_of(frame, states) == ()
    assert events_of(replace(frame, outcome="collision"), states) == ("collision",)
    lifted = replace(states[3], F_z_min=(3000.0, 3000.0, 0.0, 2000.0))
    assert events_of(frame, [*states[:3], lifted]) == ("lift_off",)
    fallback = replace(frame, plan=replace(frame.plan, is_fallback=True))
    assert "fallback" in events_of(fallback, states)


def test_a_cycle_with_an_event_pauses_the_run_with_a_notification(app):
    steps(app, 2)
    notes = []
    app._notifier = lambda _client: lambda *note: notes.append(note)
    with app.runner._lock:  # a cycle that fell back, as the planner records one
        last = app.runner._records[-1]
        # ahead of the display, so that only a playing display reaches it
        ahead = replace(last.frame, t_start=last.t + 1.5)
        fell_back = replace(ahead, plan=replace(ahead.plan, is_fallback=True))
        index = last.index + 1000  # apart from the cycles the runner goes on recording
        app.runner._records.append(Record(index, fell_back, last.states, ("fallback",)))
    ours = f"fallback at t = {last.t + 1.5:.1f} s (cycle {index},"
    app.runner.play()

    def paused_for_ours() -> bool:
        if not app.runner.playing and not any(ours in body for _, body, _ in notes):
            app.runner.play()  # paused by a fallback of the run itself: go on
        return any(ours in body for _, body, _ in notes) and not app.runner.playing

    wait_for(paused_for_ours, 60, "the pause")
    assert ("Paused", "yellow") in [(title, colour) for title, _, colour in notes]
    assert app._announced >= index
    app.draw()
    assert f"fallback at t = {last.t + 1.5:.1f} s" in app.panel.timeline_note.content


def test_a_baseline_is_kept_across_runs_and_drawn_with_them(app):
    steps(app, 3)
    recorded = app.runner.records()
    baseline = app.runner.keep_baseline()
    assert len(baseline.path) == 1 + sum(len(r.states) for r in recorded)
    assert baseline.t == tuple(s.t for r in recorded for s in r.states)
    app.runner.reset()
    wait_for(lambda: not app.runner.records(), what="the new run")
    view = app.runner.view()
    assert view.baseline is baseline
    steps(app, 2)
    app.draw()
    assert app.scene.ghost.points.shape == (len(baseline.path) - 1, 2, 3)
    t, _u, ghost_u = app.panel.plot_speed.data[:3]
    inside = (t >= baseline.t[0]) & (t <= baseline.t[-1])
    assert inside.any() and np.isfinite(ghost_u[inside]).all()
    assert np.isnan(ghost_u[~inside]).all()
    assert "**baseline** (paper_s1, variable): running" in app.panel.readout.content
    notes = []
    app.clear_baseline(lambda *note: notes.append(note))
    app.draw()
    assert app.runner.view().baseline is None and notes[-1][0] == "Baseline cleared"
    ghost = app.scene.ghost.points
    assert np.allclose(ghost[:, 0], ghost[:, 1])  # no ghost: a segment of no length
    assert np.isnan(app.panel.plot_speed.data[2]).all()
    assert "**baseline**" not in app.panel.readout.content
    app.clear_baseline(lambda *note: notes.append(note))
    assert notes[-1][0] == "Clear baseline"  # none kept: said so, nothing changes


def test_the_readout_compares_the_times_to_goal(app):
    view = app.runner.view()
    kept = Baseline("paper_s1", "variable", "reached", 27.5, ((0.0, 0.0),), (), ())
    line = baseline_line(replace(view, baseline=kept, time_to_goal=26.0))
    assert line == (
        "**baseline** (paper_s1, variable): reached the goal at 27.5 s; this run 26.0 s (-1.5 s)"
    )


def test_play_pauses_at_each_event_cycle_and_stops_at_the_end_of_the_run(app):
    assert app.upload("wall_ahead.toml", WALL_AHEAD.encode(), lambda *note: None)
    wait_for(lambda: app.runner.sim.scenario.name == "wall_ahead", what="the upload")
    updates = app.updates
    wait_for(lambda: app.updates > updates + 1, what="a draw of the new run")
    paused_at = []
    for _ in range(10):
        announced = app._announced
        app.runner.play()
        wait_for(lambda a=announced: app._announced > a and not app.runner.playing, 120, "a pause")
        paused_at.append(app.runner.view().t)
        if app.runner.sim.outcome != "running":
            break
    # Every cycle falls back (the wall is nearer than the stopping distance), and the display
    # stops at the start of each, one replanning period (0.5 s) apart, however late a draw is.
    assert paused_at == pytest.approx([0.5 * k for k in range(len(paused_at))])
    assert app.runner.sim.outcome == "collision" and len(paused_at) >= 2
    app.runner.play()  # on to the collision itself, where the run is over: Play is offered again
    wait_for(lambda: not app.runner.playing, 60, "the end of the run")
    end = app.runner.view()
    assert end.outcome == "collision" and end.t == app.runner.sim.plant.state.t
