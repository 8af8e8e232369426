"""Why this plan, in-process: the chosen trajectory coloured by its planned speed, its speed
profile in the speed plot, every candidate's status, cost, iterations and solve time, and a
clicked candidate's terms of J (Eq. 26-31)."""

import numpy as np
import pytest

from agv_core.vehicle.params import VehicleParams
from app import style
from app.panel import candidate_details
from app.scene import CandidateKey
from tests.app.test_timeline import steps
from tests.app.wire import Wire


def test_the_chosen_plan_is_explained(app):
    steps(app, 2)
    app.draw()
    view = app.runner.view()
    plan = view.frame.plan
    traj = plan.trajectory
    colours = app.scene.candidates["chosen"].colors
    assert colours.shape == (len(traj.x) - 1, 2, 3)
    mid = (traj.U[0] + traj.U[1]) / 2
    assert tuple(colours[0, 0]) == style.speed_colours([mid])[0]
    t, u, _ghost, planned = app.panel.plot_speed.data
    ahead = t > view.t + 1e-9
    assert ahead.any() and np.isnan(u[ahead]).all()  # the plan goes beyond the present
    assert np.isfinite(planned[ahead]).any()
    table = app.panel.candidates.content
    assert table.count("\n| ") == len(plan.candidates) + 1  # the header and a row each
    if plan.chosen is not None:
        assert "| **chosen** |" in table
        assert f"{plan.best.iterations} |" in table


def test_every_plot_has_labelled_axes(app):
    for plot in (app.panel.plot_speed, app.panel.plot_steer, app.panel.plot_loads):
        x, y = plot.axes
        assert x["label"] == "t [s]" and "[" in y["label"]
    # The speed axis is fixed over every speed the truck can reach (its NaN-led baseline and
    # plan lines blank an autoranged uPlot): from standstill to U_max.
    low, high = app.panel.plot_speed.scales["y"]["range"]
    assert low == 0.0 and high >= VehicleParams().U_max


def aim_point(goal, start, R_lidar: float) -> np.ndarray:
    """Where the planner aims: one LIDAR range beyond the goal on the line from the truck
    through it (agv_core.sim.closed_loop.Simulation.goal), when the goal is still ahead."""
    target = np.array([goal.x, goal.y])
    to_goal = target - start
    along = np.array([np.cos(goal.phi_g), np.sin(goal.phi_g)])
    if to_goal @ along <= 0.0:
        return target
    return target + R_lidar * to_goal / np.linalg.norm(to_goal)


def test_the_cost_terms_of_each_solved_candidate_add_up_to_its_J(app):
    steps(app, 3)
    settings = app.runner.settings
    w, goal = settings.weights, app.runner.scenario.goal
    checked = 0
    for r in app.runner.records():
        assert len(r.costs) == len(r.frame.plan.candidates)
        for c, cost in zip(r.frame.plan.candidates, r.costs, strict=True):
            if c.solution is None:
                assert cost.terms is None
                continue
            assert cost.total == pytest.approx(c.cost, rel=1e-9)  # IPOPT's J at its solution
            terms = {t.name: t.value for t in cost.terms}
            traj = c.trajectory
            assert terms["horizon w_t T_p"] == pytest.approx(w.w_t * traj.t[-1], rel=1e-12)
            start = np.array([traj.x[0], traj.y[0]])
            end = np.array([traj.x[-1], traj.y[-1]])
            aim = aim_point(goal, start, settings.R_lidar)
            s_0 = np.hypot(np.linalg.norm(start - aim), 1.0)  # smoothed over 1 m
            s_T = np.hypot(np.linalg.norm(end - aim), 1.0)
            assert terms["goal distance w_goal s_T/s_0"] == pytest.approx(
                w.w_goal * s_T / s_0, rel=1e-9
            )
            assert all(t.value >= 0.0 for t in cost.terms)  # every term of J is a penalty
            checked += 1
    assert checked >= 3


def _click(wire: Wire, name: str) -> None:
    wire.send(
        "SceneNodeClickMessage",
        name=name,
        instance_index=None,
        ray_origin=(0.0, 0.0, 50.0),
        ray_direction=(0.0, 0.0, -1.0),
        screen_pos=(0.5, 0.5),
        modifier=None,
    )


def _shown(wire: Wire, text: str) -> dict:
    return wire.wait_for(
        lambda m: text in (m.get("props") or m.get("updates") or {}).get("_markdown", ""), 30.0
    )


def test_a_clicked_candidate_shows_its_terms_and_itself_in_that_tab_only(app):
    steps(app, 2)
    app.draw()
    record = app.runner.view().record
    assert record is not None and app.scene.picks
    first, second = Wire(app.port), Wire(app.port)
    try:
        first.join()
        second.join()
        _click(first, "/trajectories/pick/c0")
        c = record.frame.plan.candidates[0]
        message = _shown(first, f"Clicked candidate {'-'.join(map(str, c.sequence))}")
        content = message["props"]["_markdown"]
        assert f"cycle {record.index}" in content and c.status in content
        assert f"{c.iterations} iterations" in content and "Eq. (29)" in content
        first.wait_for(
            lambda m: m["type"] == "LineSegmentsMessage" and m["name"] == "/why/clicked", 30.0
        )
        (clicked,) = app.panel._clicked  # the first tab's, not the second's
        assert clicked == min(app.server.get_clients())
        # The Timeline replays cycle 0: its candidates are drawn and can be clicked.
        app.runner.show_record(0)
        app.draw()
        assert app.runner.view().record.index == 0
        _click(first, "/trajectories/pick/c0")
        _shown(first, "cycle 0, replan at t = 0.0 s")
    finally:
        first.close()
        second.close()


def test_a_candidate_of_a_cycle_no_longer_recorded_says_so(app):
    steps(app, 1)
    wire = Wire(app.port)
    try:
        wire.join()
        client = next(iter(app.server.get_clients().values()))
        run = app.runner.run
        app.candidate_clicked(client, CandidateKey(run - 1, 0, 0))  # a run since reset
        _shown(wire, "cycle 0 is no longer recorded")
        app.candidate_clicked(client, CandidateKey(run, 0, 99))
        _shown(wire, "cycle 0 has no candidate 99")
    finally:
        wire.close()
    assert "no longer recorded" in candidate_details(None, 7, 0)
