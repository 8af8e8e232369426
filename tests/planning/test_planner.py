"""The planner: comparator, solver cache, warm start, carry-over (Eq. 3) and fallbacks."""

import math
from dataclasses import replace

import numpy as np
import pytest

from agv_core.planning import (
    Candidate,
    ConvexRegion,
    Goal,
    Planner,
    PlannerSettings,
    PlanningState,
    Weights,
    choose,
    horizon_floor,
)
from tests.planning.conftest import NORTH, TEST_SETTINGS, corridor_north

GOAL = Goal(0.0, 300.0, approach_deg=90.0)


def fake(cost: float, success: bool) -> Candidate:
    return Candidate(
        sequence=(0,),
        status="Solve_Succeeded" if success else "Infeasible",
        success=success,
        cost=cost,
        solve_time_s=0.0,
        iterations=0,
        trajectory=None,
    )


def test_a_goal_takes_its_approach_in_degrees_and_by_keyword_only():
    assert Goal(0.0, 1.0, approach_deg=90.0).phi_g == pytest.approx(math.pi / 2)
    assert Goal(0.0, 1.0, approach_deg=-45.0).phi_g == pytest.approx(-math.pi / 4)
    with pytest.raises(TypeError):
        Goal(0.0, 1.0, math.pi / 2)  # type: ignore[misc]


def test_comparator_picks_the_lowest_successful_cost():
    candidates = [fake(2.0, True), fake(0.5, False), fake(1.5, True), fake(math.nan, True)]
    assert choose(candidates) == 2
    assert choose([fake(0.1, False)]) is None
    assert choose([]) is None


def test_planner_executes_the_candidate_towards_the_goal(cache):
    east = ConvexRegion.from_rows([(0, -1, 5.0), (0, 1, 80.0), (-1, 0, 5.0)], "opening")
    planner = Planner(TEST_SETTINGS, cache=cache)
    plan = planner.plan(PlanningState.first(0.0, 0.0, NORTH, 10.0), [[east], [corridor_north()]],
                        GOAL, labels=[(7,), (3,)])  # fmt: skip
    assert all(c.success for c in plan.candidates)
    assert plan.chosen == 1 and plan.best.sequence == (3,)
    assert plan.best.cost < plan.candidates[0].cost
    assert not plan.is_fallback
    # The executed commands are the chosen trajectory's first t_exec = 0.5 s.
    assert plan.commands.t_exec == pytest.approx(0.5)
    assert plan.commands.U[-1] == pytest.approx(plan.trajectory.at(0.5, "U"), abs=1e-3)


def test_changing_weights_or_u_threshold_does_not_rebuild_a_solver(cache):
    planner = Planner(TEST_SETTINGS, cache=cache)
    state = PlanningState.first(0.0, 0.0, NORTH, 20.0)
    first = planner.plan(state, [[corridor_north()]], GOAL)
    planner.reset()
    planner.plan(state, [[corridor_north()]], GOAL)
    builds = cache.builds
    for settings in (
        replace(TEST_SETTINGS, U_threshold=14.0),
        replace(TEST_SETTINGS, weights=Weights(w_t=0.5, w_psi=0.1)),
        replace(TEST_SETTINGS, mode="constant"),
    ):
        planner.settings = settings
        planner.reset()
        plan = planner.plan(state, [[corridor_north()]], GOAL)
        assert plan.best is not None
    assert cache.builds == builds
    # The parameter took effect: U_threshold = 14 m/s changed the plan's terminal speed.
    planner.settings = replace(TEST_SETTINGS, U_threshold=14.0)
    planner.reset()
    low = planner.plan(state, [[corridor_north()]], GOAL)
    assert low.trajectory.U[-1] <= 14.0 + 1e-3 < first.trajectory.U[-1]


def test_next_step_is_warm_started_and_carries_u_a_x_delta_over(cache):
    planner = Planner(TEST_SETTINGS, cache=cache)
    first = planner.plan(PlanningState.first(0.0, 0.0, NORTH, 20.0), [[corridor_north()]], GOAL)
    tr = first.trajectory
    state = PlanningState.measured(
        *(float(tr.at(0.5, k)) for k in ("x", "y", "psi", "U", "V", "r")), first
    )
    # Eq. (3): U, a_x and delta_f start where the previous plan was at the end of t_exec.
    assert (state.U_carry, state.a_x_carry, state.delta_f_carry) == first.carry_over()
    second = planner.plan(state, [[corridor_north()]], GOAL)
    c = second.best
    assert c.initial_guess == "shifted"
    assert c.iterations < first.best.iterations
    assert second.commands.U[0] == pytest.approx(state.U_carry, abs=1e-9)
    assert second.commands.a_x[0] == pytest.approx(state.a_x_carry, abs=1e-9)
    assert second.commands.delta_f[0] == pytest.approx(state.delta_f_carry, abs=1e-9)


def test_a_sequence_that_cannot_be_posed_is_a_failed_candidate_not_an_exception(cache):
    ragged = ConvexRegion(np.array([1.0, 0.0]), np.array([0.0]), np.array([1.0, 2.0]))
    plan = Planner(TEST_SETTINGS, cache=cache).plan(
        PlanningState.first(0.0, 0.0, NORTH, 20.0), [[ragged]], GOAL
    )
    assert not plan.candidates[0].success and plan.candidates[0].status.startswith("Error")
    assert plan.is_fallback and plan.chosen is None
    assert "braking" in plan.reason


DEGENERATE = {
    "no sub-region": [],
    "a NaN bound": [ConvexRegion.from_rows([(1.0, 0.0, np.nan), (-1.0, 0.0, 5.0)])],
    "an infinite bound": [ConvexRegion.from_rows([(1.0, 0.0, np.inf), (-1.0, 0.0, 5.0)])],
    "a bound that is no number": [
        ConvexRegion(np.array([1.0]), np.array([0.0]), np.array(["far"]))
    ],
}


@pytest.mark.parametrize("name", DEGENERATE)
def test_a_degenerate_sequence_is_a_failed_candidate_beside_a_good_one(cache, name):
    plan = Planner(TEST_SETTINGS, cache=cache).plan(
        PlanningState.first(0.0, 0.0, NORTH, 20.0), [DEGENERATE[name], [corridor_north()]], GOAL
    )
    bad, good = plan.candidates
    assert bad.status == "Error: sequence not posable" and not bad.success
    assert good.success and plan.chosen == 1


def test_a_sequence_of_things_that_are_not_regions_is_a_bug_that_raises(cache):
    # Only what posing a real sequence can raise is a failed candidate; a caller's bug surfaces.
    with pytest.raises(AttributeError):
        Planner(TEST_SETTINGS, cache=cache).plan(
            PlanningState.first(0.0, 0.0, NORTH, 20.0), [[(1.0, 0.0, 5.0)]], GOAL
        )


def test_a_failing_solve_is_a_failed_candidate_not_an_exception(cache):
    poisoned = ConvexRegion.from_rows([(1.0, 0.0, np.nan), (-1.0, 0.0, 5.0)])
    nowhere = ConvexRegion.from_rows([(0.0, 0.0, -1.0)])  # 0 x + 0 y <= -1 holds nowhere
    plan = Planner(TEST_SETTINGS, cache=cache).plan(
        PlanningState.first(0.0, 0.0, NORTH, 20.0), [[poisoned], [nowhere]], GOAL
    )
    assert [c.success for c in plan.candidates] == [False, False]
    # The impossible row costs exactly its 1 m violation at every node.
    assert plan.candidates[1].max_violation == pytest.approx(1.0, abs=1e-4)
    assert plan.is_fallback


def test_no_success_reuses_the_rest_of_the_previous_plan_inside_the_safe_region(cache):
    planner = Planner(TEST_SETTINGS, cache=cache)
    first = planner.plan(PlanningState.first(0.0, 0.0, NORTH, 20.0), [[corridor_north()]], GOAL)
    unreachable = ConvexRegion.from_rows([(-1, 0, -500.0)])  # x >= 500 m
    state = PlanningState.measured(0.0, 10.0, NORTH, 20.0, 0.0, 0.0, first)
    plan = planner.plan(state, [[unreachable]], GOAL, safe_region=lambda x, y: np.abs(x) < 6)
    assert not plan.candidates[0].success
    assert plan.is_fallback and "reusing" in plan.reason
    assert plan.trajectory.y[0] == pytest.approx(first.trajectory.at(0.5, "y"))
    assert plan.trajectory.T_p == pytest.approx(first.trajectory.T_p - 0.5)


def test_no_success_and_the_previous_plan_outside_the_safe_region_brakes(cache):
    planner = Planner(TEST_SETTINGS, cache=cache)
    first = planner.plan(PlanningState.first(0.0, 0.0, NORTH, 20.0), [[corridor_north()]], GOAL)
    unreachable = ConvexRegion.from_rows([(-1, 0, -500.0)])
    state = PlanningState.measured(0.0, 10.0, NORTH, 20.0, 0.0, 0.0, first)
    plan = planner.plan(state, [[unreachable]], GOAL, safe_region=lambda x, y: y < 30.0)
    assert plan.is_fallback and "braking" in plan.reason
    # Braking: the jerk-limited deceleration (J_max = 5 m/s^3) reaches -2.5 m/s^2 in 0.5 s...
    assert plan.commands.a_x[-1] == pytest.approx(state.a_x_carry - 2.5, abs=0.15)
    # ...and once braking the speed only falls, until the truck (almost) stops.
    braking = plan.trajectory.U[plan.trajectory.t >= 0.5]
    assert np.all(np.diff(braking) <= 1e-9) and braking[-1] < 1.0


def test_horizon_floor_follows_stopping_distance_and_range():
    s = PlannerSettings()
    # 20 m/s: 0.5 s + 20 / (2 * 4.34) s covers the stopping distance; 0.5 * 100 / 20 = 2.5 s.
    assert horizon_floor(20.0, -4.34, s) == pytest.approx(0.5 + 20.0 / 8.68)
    # 10 m/s: half the range at 10 m/s, 5 s, exceeds 0.5 + 10 / (2 * 3.99).
    assert horizon_floor(10.0, -3.99, s) == pytest.approx(5.0)
    # Never at or above T_p,max (Eq. 13).
    assert horizon_floor(1.0, -3.6, s) < s.T_p_max


def test_settings_refuse_bad_values_naming_the_field():
    with pytest.raises(ValueError, match="mode"):
        PlannerSettings(mode="fast")
    with pytest.raises(ValueError, match="T_p_min"):
        PlannerSettings(T_p_min=12.0)
    with pytest.raises(ValueError, match="w_t"):
        Weights(w_t=-1.0)
    with pytest.raises(ValueError, match="max_phases"):
        PlannerSettings(max_phases=2.5)
    with pytest.raises(ValueError, match="coarse_degree"):
        PlannerSettings(coarse_degree=1)
    with pytest.raises(ValueError, match="coarse_speed"):
        PlannerSettings(coarse_speed=-1.0)
    # A scenario file's 6.0 is the integer 6 (TOML numbers may arrive as floats).
    assert PlannerSettings(max_phases=6.0).max_phases == 6


def test_steps_at_speed_use_the_coarse_mesh_and_slower_ones_the_fine_one(cache):
    s = TEST_SETTINGS
    fine, coarse = (s.intervals, s.degree), (s.coarse_intervals, s.coarse_degree)
    assert coarse != fine and s.coarse_intervals * s.coarse_degree < s.intervals * s.degree

    def mesh(settings, U0):
        plan = Planner(settings, cache=cache).plan(
            PlanningState.first(0.0, 0.0, NORTH, U0), [[corridor_north()]], GOAL
        )
        assert plan.best is not None and plan.best.success
        shape = plan.best.solution.shape
        return shape.intervals, shape.degree

    assert mesh(s, s.coarse_speed) == coarse
    assert mesh(s, s.coarse_speed - 2.0) == fine
    assert mesh(replace(s, coarse_speed=40.0), 25.0) == fine


@pytest.mark.parametrize(("model", "floor"), [("kinematic", 0.1), ("none", 1.0)])
def test_a_truck_braked_to_a_stop_plans_to_move_off_again(cache, model, floor):
    # The paper's 3-DoF model is singular at U -> 0: its plans start from 1 m/s; the blended
    # model's from U_floor = 0.1 m/s.
    settings = replace(TEST_SETTINGS, low_speed_model=model)
    plan = Planner(settings, cache=cache).plan(
        PlanningState.first(0.0, 0.0, NORTH, 0.05), [[corridor_north()]], GOAL
    )
    assert plan.best is not None and not plan.is_fallback
    assert plan.commands.U[0] == pytest.approx(floor)
    assert plan.trajectory.U.max() > 5.0


def _turning_first_plan(planner: Planner):
    """A solved plan that bears right, gently, towards a goal ahead and to the east."""
    wide = ConvexRegion.from_rows([(1, 0, 200.0), (-1, 0, 200.0), (0, 1, 200.0), (0, -1, 10.0)])
    goal = Goal(40.0, 200.0, approach_deg=90.0)
    first = planner.plan(PlanningState.first(0.0, 0.0, NORTH, 15.0), [[wide]], goal)
    assert not first.is_fallback and first.trajectory.x[-1] > 5.0
    return first, goal


def _after_execution(plan):
    """The planning state where the plan has the truck after t_exec = 0.5 s."""
    names = ("x", "y", "psi", "U", "V", "r")
    return PlanningState.measured(*(float(plan.trajectory.at(0.5, k)) for k in names), plan)


def _tube(trajectory, width: float):
    from shapely import contains_xy
    from shapely.geometry import LineString

    tube = LineString(np.column_stack((trajectory.x, trajectory.y))).buffer(width)
    return lambda x, y: contains_xy(tube, x, y)


def test_a_second_failure_in_a_row_brakes_along_the_last_good_path(cache):
    planner = Planner(TEST_SETTINGS, cache=cache)
    first, goal = _turning_first_plan(planner)
    unreachable = ConvexRegion.from_rows([(-1, 0, -500.0)])  # x >= 500 m
    safe = _tube(first.trajectory, 2.5)
    state = _after_execution(first)
    reuse = planner.plan(state, [[unreachable]], goal, safe_region=safe)
    assert reuse.is_fallback and "reusing" in reuse.reason
    state = _after_execution(reuse)
    brake = planner.plan(state, [[unreachable]], goal, safe_region=safe)
    # The stale rest is not reused twice: the truck brakes, still turning along the path.
    assert brake.is_fallback and "braking along" in brake.reason
    tr = brake.trajectory
    assert np.all(safe(tr.x, tr.y))
    assert tr.U[-1] < 1.0 and np.all(np.diff(tr.U[tr.t >= 0.5]) <= 1e-9)
    assert tr.psi[-1] < state.psi - 0.05  # kept turning right (clockwise) while braking


def test_braking_along_the_path_is_refused_when_it_leaves_the_safe_region(cache):
    planner = Planner(TEST_SETTINGS, cache=cache)
    first, goal = _turning_first_plan(planner)
    unreachable = ConvexRegion.from_rows([(-1, 0, -500.0)])
    state = _after_execution(first)
    narrow = _tube(first.trajectory.after(0.5), 0.05)  # the rest itself is in, nothing else
    planner.plan(state, [[unreachable]], goal, safe_region=narrow)
    state = _after_execution(planner.previous)
    plan = planner.plan(state, [[unreachable]], goal, safe_region=lambda x, y: y < -1e9)
    assert plan.is_fallback and "braking straight" in plan.reason
    assert abs(plan.trajectory.delta_f[-1]) < abs(plan.trajectory.delta_f[0]) + 1e-9


def test_a_cold_plan_with_the_goal_in_range_converges(cache):
    # The cold guess ends on the goal, where psi_frg (Eq. 28) = atan2(0, 0) has no derivative:
    # IPOPT must still start from finite numbers and converge.
    planner = Planner(TEST_SETTINGS, cache=cache)
    near = Goal(0.0, 60.0, approach_deg=90.0)
    plan = planner.plan(PlanningState.first(0.0, 0.0, NORTH, 15.0), [[corridor_north()]], near)
    best = plan.candidates[0]
    assert best.converged, best.status
    assert not plan.is_fallback
    assert np.hypot(plan.trajectory.x[-1], plan.trajectory.y[-1] - near.y) < 5.0


def test_a_previous_plan_that_leaves_the_new_sub_region_at_once_is_not_re_cut_into_it(cache):
    # The previous (two-phase) plan runs up x = 0; the new sub-region is a wedge whose left edge
    # leans 5 deg to the right from 1 m left of the truck, so that plan leaves it after 11 m.
    # Re-cut into it, the guess would stop there: a 0.8 s horizon, far below the floor of
    # Eq. (13) (2.8 s at 15 m/s). The cold polyline guess is used instead.
    planner = Planner(TEST_SETTINGS, cache=cache)
    near = ConvexRegion.from_rows([(1, 0, 5.0), (-1, 0, 5.0), (0, -1, 5.0), (0, 1, 30.0)])
    first = planner.plan(
        PlanningState.first(0.0, 0.0, NORTH, 15.0), [[near, corridor_north()]], GOAL
    )
    assert first.best.success and first.best.solution.nodes.durations.size == 2
    tr = first.trajectory
    state = PlanningState.measured(
        *(float(tr.at(0.5, k)) for k in ("x", "y", "psi", "U", "V", "r")), first
    )
    assert abs(state.x) < 0.3
    lean = np.tan(np.radians(5.0))
    edge = (-1.0, lean, 1.0 - state.x + lean * state.y)  # x >= state.x - 1 + lean (y - y0)
    east = ConvexRegion.from_rows([edge, (1, 0, 40.0), (0, -1, 5.0 - state.y)], "opening")
    second = planner.plan(state, [[east]], GOAL)
    assert second.best is not None and second.best.initial_guess == "polyline"
    assert second.best.converged
