"""Pruning: the lower bound on J (agv_core.planning.bound) and the comparator that skips solves
by it (``PlannerSettings.prune``)."""

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import minimize

from agv_core.planning import ConvexRegion, Goal, Planner, PlannerSettings, PlanningState
from agv_core.planning.bound import (
    REACH_MARGIN,
    ROW_TOLERANCE,
    distances_within,
    jerk_energy,
    lower_bound,
    reach,
    step_reach,
    terminal_polygon,
)
from agv_core.planning.candidates import WarmStarts, new_step
from agv_core.planning.executor import ProcessExecutor
from agv_core.planning.footprint import footprint_circles
from agv_core.planning.halfplanes import rows_of
from agv_core.planning.ocp import IAX, IU
from agv_core.planning.plan import PRUNED
from agv_core.vehicle.envelope import a_x_max
from agv_core.vehicle.params import VehicleParams
from tests.planning.conftest import NORTH, TEST_SETTINGS, corridor_north, l_shape

VEHICLE = VehicleParams()
GOAL = Goal(0.0, 300.0, approach_deg=90.0)
PRUNE = replace(TEST_SETTINGS, prune=True)
NO_PRUNING = replace(TEST_SETTINGS, prune=False)
ALL_AT_ONCE = replace(PRUNE, prune_round=10)  # one round: every candidate solved and bounded


def short(y_top: float) -> ConvexRegion:
    """|x| <= 6 from y = -5 up to y_top: a corridor north that ends short of the goal."""
    return ConvexRegion.from_rows([(1, 0, 6), (-1, 0, 6), (0, -1, 5), (0, 1, y_top)])


def sequences() -> list[list[ConvexRegion]]:
    """Four candidates from the origin heading north, the goal 300 m north: the open corridor
    is the cheapest, the others end short of it or turn away."""
    return [[short(70.0)], [corridor_north()], list(l_shape()), [short(85.0)]]


# ----- the bound's parts, against independent calculations -----
def test_the_distance_to_a_polygon_within_a_radius_matches_a_dense_sampling():
    rows = np.array([[1.0, 0.0, 30.0], [-1.0, 0.0, 10.0], [0.0, -1.0, -20.0], [0.6, 0.8, 70.0]])
    polygon = terminal_polygon(rows, np.zeros(2), 100.0, 0.0)
    goal, radii = np.array([-80.0, 120.0]), np.array([25.0, 40.0, 60.0, 150.0])
    xs, ys = np.meshgrid(np.linspace(-12, 32, 881), np.linspace(18, 102, 1681))
    inside = np.all(
        rows[:, 0, None, None] * xs + rows[:, 1, None, None] * ys <= rows[:, 2, None, None], axis=0
    )
    got = distances_within(polygon, goal, np.zeros(2), radii)
    for r, d in zip(radii, got, strict=True):
        keep = inside & (np.hypot(xs, ys) <= r)
        sampled = np.min(np.hypot(xs[keep] - goal[0], ys[keep] - goal[1]))
        assert sampled - 0.1 <= d <= sampled + 1e-9  # the grid's spacing is 0.05 m
    assert distances_within(polygon, goal, np.zeros(2), np.array([10.0]))[0] == math.inf


def test_the_reach_at_constant_speed_is_the_margined_distance():
    out = reach(VEHICLE, 12.0, 0.0, 0.0, 5.0)
    assert out.distance[-1] == pytest.approx(REACH_MARGIN * 12.0 * out.t[-1])


def test_the_reach_stays_above_the_fastest_speeds_exact_distance():
    U0, a0, J = 8.0, -1.0, VEHICLE.J_max

    def rhs(t, y):
        a = min(float(a_x_max(y[0], VEHICLE.envelope)), a0 + J * t, 4.0)
        return [a if y[0] < VEHICLE.U_max else 0.0, y[0]]

    exact = solve_ivp(rhs, (0.0, 10.0), [U0, 0.0], max_step=1e-3, rtol=1e-9, atol=1e-9)
    out = reach(VEHICLE, U0, a0, J, 10.0)
    travelled = np.interp(out.t, exact.t, exact.y[1])
    assert np.all(out.distance >= REACH_MARGIN * travelled - 1e-9)
    assert out.distance[-1] <= REACH_MARGIN * travelled[-1] * 1.01  # and not far above


@pytest.mark.parametrize(
    "T, excess, slack",
    [(3.0, 1.0, 0.5), (3.0, 1.0, -0.2), (5.0, 2.0, 0.0), (4.0, -1.0, -0.5), (4.0, 0.3, 2.0)],
)
def test_the_least_jerk_energy_matches_a_discretised_least_norm_problem(T, excess, slack):
    """min integral of J^2 with integral (T - s)^2 / 2 J >= excess (the distance it adds) and
    integral (T - s) J <= slack (the end speed it adds), J piecewise constant on 400 steps."""
    n = 400
    ds = T / n
    s = (np.arange(n) + 0.5) * ds
    f, g = (T - s) ** 2 / 2 * ds, (T - s) * ds
    rows = [
        {"type": "ineq", "fun": lambda J: f @ J - excess, "jac": lambda J: f},
        {"type": "ineq", "fun": lambda J: slack - g @ J, "jac": lambda J: -g},
    ]
    options = {"ftol": 1e-12, "maxiter": 500}
    least = minimize(
        lambda J: ds * J @ J, np.zeros(n), jac=lambda J: 2 * ds * J, constraints=rows,
        method="SLSQP", options=options,
    )  # fmt: skip
    got = float(jerk_energy(np.array(T), np.array(excess), np.array(slack)))
    assert got == pytest.approx(least.fun, rel=1e-3, abs=1e-9)


def test_the_cutoff_bound_exceeds_the_cutoff_exactly_when_the_bound_does():
    s = PlannerSettings()
    xi0 = np.array([0.0, 0.0, NORTH, 20.2, 0.0, 0.0, 0.0, 0.0])
    rows = np.array([[1.0, 0.0, 5.0], [-1.0, 0.0, 5.0], [0.0, -1.0, 5.0]])
    args = (s, xi0, np.array([0.0, 300.0]), 2.8, rows, step_reach(s, VEHICLE, xi0))
    exact, without = lower_bound(*args), lower_bound(*args, jerk=False)
    assert exact > without + 0.01  # the plan cannot speed up for free
    for cutoff in np.linspace(without - 0.01, exact + 0.01, 9):
        got = lower_bound(*args, cutoff=float(cutoff))
        assert without <= got <= exact and (got > cutoff) == (exact > cutoff)


def distance_and_jerk(solution) -> tuple[float, float, float, float, float]:
    """T_p, the integrals of U and of J_x^2, <(T - s)^2 / 2, J_x> and <T - s, J_x>, each by
    the OCP's own LGR quadrature at the collocation points."""
    nodes, mesh = solution.nodes, solution.mesh
    n_col, T = solution.shape.n_col, nodes.T_p
    starts = np.concatenate(([0.0], np.cumsum(nodes.durations)[:-1]))
    U_int = E = f_J = g_J = 0.0
    for i, dur in enumerate(nodes.durations):
        cols = slice(i * n_col, (i + 1) * n_col)
        s = starts[i] + dur * (mesh.tau[:-1] + 1) / 2
        w, J = dur / 2 * mesh.w, nodes.Z[1, cols]
        U_int += w @ nodes.X[IU, cols]
        E += w @ J**2
        f_J += w @ ((T - s) ** 2 / 2 * J)
        g_J += w @ ((T - s) * J)
    return T, U_int, E, f_J, g_J


T_MIN = 2.8  # [s] a horizon floor for the two bounds below


def bound_at_20(goal_north: float) -> tuple[PlannerSettings, float]:
    """The bound at constant 20 m/s heading north in a 10 m wide strip open ahead, the goal
    ``goal_north`` metres ahead."""
    s = replace(PlannerSettings(), mode="constant")
    xi0 = np.array([0.0, 0.0, NORTH, 20.0, 0.0, 0.0, 0.0, 0.0])
    rows = np.array([[1.0, 0.0, 5.0], [-1.0, 0.0, 5.0], [0.0, -1.0, 5.0]])
    goal = np.array([0.0, goal_north])
    return s, lower_bound(s, xi0, goal, T_MIN, rows, step_reach(s, VEHICLE, xi0))


def test_a_goal_within_reach_leaves_only_the_horizon_floor():
    s, got = bound_at_20(50.0)
    T_min = T_MIN
    s_0 = math.hypot(50.0, 1.0)
    assert got == pytest.approx(1.0 / s_0 + s.weights.w_t * (T_min - ROW_TOLERANCE))


def test_a_far_goal_costs_the_best_trade_of_horizon_against_distance():
    s, got = bound_at_20(300.0)
    T_min = T_MIN
    # At constant speed the end lies at most 1.02 U0 T ahead, and within the range.
    T = np.linspace(T_min - ROW_TOLERANCE, s.T_p_max, 200_001)
    ahead = np.minimum(REACH_MARGIN * 20.0 * T, s.R_lidar * math.sqrt(1 + ROW_TOLERANCE))
    s_0 = math.hypot(300.0, 1.0)
    exact = np.min(s.weights.w_t * T + np.sqrt((300.0 - ahead) ** 2 + 1.0) / s_0)
    assert exact - s.weights.w_t * 0.02 - 1e-6 <= got <= exact + 1e-9


# ----- the bound on real OCPs -----
CASES = {
    "variable 10 m/s": (PlanningState.first(0.0, 0.0, NORTH, 10.0), {}),
    "variable 20 m/s": (PlanningState.first(0.0, 0.0, NORTH, 20.0), {}),
    "constant 20 m/s": (PlanningState.first(0.0, 0.0, NORTH, 20.0), {"mode": "constant"}),
    "body 10 m/s": (PlanningState.first(0.0, 0.0, NORTH, 10.0), {"footprint": "body"}),
}


@pytest.mark.parametrize("case", CASES)
def test_no_usable_candidate_costs_less_than_its_bound(cache, case):
    state, changes = CASES[case]
    settings = replace(ALL_AT_ONCE, **changes)
    planner = Planner(settings, cache=cache)
    plan = planner.plan(state, sequences(), GOAL)
    step = new_step(settings, VEHICLE, state, GOAL, 0.5, planner._stop_decel, WarmStarts())
    circles = footprint_circles(settings, VEHICLE)
    front = circles.offsets[0] if circles is not None else 0.0
    usable = [(c, seq) for c, seq in zip(plan.candidates, sequences(), strict=True) if c.success]
    assert len(usable) >= 3
    for c, seq in usable:
        assert math.isfinite(c.lower_bound) and c.lower_bound <= c.cost
        rows = rows_of(seq[-1])
        rows[:, 2] -= rows[:, 0] * step.origin[0] + rows[:, 1] * step.origin[1]
        with_jerk = lower_bound(settings, step.xi0, step.goal, step.T_p_min, rows, step.reach,
                                front)  # fmt: skip
        assert c.lower_bound <= with_jerk <= c.cost


@pytest.mark.parametrize("speed", [10.0, 20.0])
def test_the_distance_and_end_speed_of_a_plan_are_what_its_jerk_adds(cache, speed):
    """The identities the jerk term's bound rests on, on solved OCPs: the integral of U is
    U0 T + a0 T^2 / 2 + <(T - s)^2 / 2, J_x>, the end speed U0 + a0 T + <T - s, J_x>, and no
    plan spends less jerk energy than ``jerk_energy`` says its distance and end speed need."""
    state = PlanningState.first(0.0, 0.0, NORTH, speed)
    plan = Planner(ALL_AT_ONCE, cache=cache).plan(state, sequences(), GOAL)
    for c in (c for c in plan.candidates if c.success):
        X = c.solution.nodes.X
        U0, a0 = X[IU, 0], X[IAX, 0]
        T, U_int, E, f_J, g_J = distance_and_jerk(c.solution)
        assert U_int == pytest.approx(U0 * T + a0 * T**2 / 2 + f_J, abs=1e-3)
        assert X[IU, -1] == pytest.approx(U0 + a0 * T + g_J, abs=1e-3)
        slack = ALL_AT_ONCE.U_threshold + ROW_TOLERANCE - U0 - a0 * T
        excess = U_int - U0 * T - a0 * T**2 / 2
        assert float(jerk_energy(np.array(T), np.array(excess), np.array(slack))) <= E + 1e-9


def test_a_pruned_candidate_is_reported_with_its_bound_and_costs_more_when_solved(cache):
    state = PlanningState.first(0.0, 0.0, NORTH, 10.0)
    pruned = Planner(PRUNE, cache=cache).plan(state, sequences(), GOAL)
    solved = Planner(ALL_AT_ONCE, cache=cache).plan(state, sequences(), GOAL)
    cut = [i for i, c in enumerate(pruned.candidates) if c.status == PRUNED]
    assert cut, "the side strips end too far from the goal to be chosen"
    for i in cut:
        c, anyway = pruned.candidates[i], solved.candidates[i]
        assert not c.success and c.iterations == 0 and c.initial_guess == "none"
        assert c.lower_bound > pruned.best.cost
        assert anyway.success and anyway.cost >= c.lower_bound  # solved anyway: J >= LB
    assert pruned.chosen == solved.chosen and pruned.best.cost == solved.best.cost


def drive(planner: Planner, steps: int) -> list:
    """Replan from where each plan is after t_exec (no noise)."""
    state, plans = PlanningState.first(0.0, 0.0, NORTH, 12.0), []
    for _ in range(steps):
        plan = planner.plan(state, sequences_at(state), GOAL)
        plans.append(plan)
        at = [float(plan.trajectory.at(0.5, k)) for k in ("x", "y", "psi", "U", "V", "r")]
        state = PlanningState.measured(*at, plan)
    return plans


def sequences_at(state: PlanningState) -> list[list[ConvexRegion]]:
    """The four sequences, moved with the truck along y."""

    def moved(region: ConvexRegion) -> ConvexRegion:
        return ConvexRegion(region.A, region.B, region.C + region.B * state.y, region.kind)

    return [[moved(r) for r in seq] for seq in sequences()]


def test_pruning_chooses_what_solving_every_candidate_chooses(cache):
    on, off = drive(Planner(PRUNE, cache=cache), 4), drive(Planner(NO_PRUNING, cache=cache), 4)
    assert sum(c.status == PRUNED for p in on for c in p.candidates) >= 4
    for a, b in zip(on, off, strict=True):
        assert a.best.sequence == b.best.sequence
        assert a.best.cost == pytest.approx(b.best.cost, rel=1e-3)
    assert sum(c.iterations for p in on for c in p.candidates) < sum(
        c.iterations for p in off for c in p.candidates
    )


def test_one_and_two_workers_prune_the_same_candidates(cache):
    settings = replace(PRUNE, prune_round=2)
    serial = drive(Planner(settings, cache=cache), 3)
    executor = ProcessExecutor(VEHICLE, workers=2)
    try:
        parallel = drive(Planner(settings, executor=executor), 3)
    finally:
        executor.close()
    for p, q in zip(serial, parallel, strict=True):
        for a, b in zip(p.candidates, q.candidates, strict=True):
            assert (a.status, a.iterations, a.cost, a.lower_bound, a.work_s) == (
                b.status, b.iterations, b.cost, b.lower_bound, b.work_s,
            )  # fmt: skip
        assert p.trajectory.x.tobytes() == q.trajectory.x.tobytes()
