"""FATROP on the stage-by-stage form of the OCP (``agv_core.planning.stages``), against IPOPT."""

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from agv_core.planning import Goal, Planner, PlannerSettings, PlanningState
from agv_core.planning.budget import iterations_within, solve_work
from agv_core.planning.halfplanes import local_padded_rows
from agv_core.planning.ocp import MultiPhaseOCP, OCPBounds, OCPParameters, OCPShape
from agv_core.planning.settings import horizon_floor, ipopt_dict
from agv_core.planning.solver_cache import SolverKey
from agv_core.planning.stages import StagedOCP
from agv_core.planning.warmstart import cold_guess
from agv_core.sim.scenario import ScenarioError, parse
from agv_core.vehicle.envelope import a_x_min
from agv_core.vehicle.params import VehicleParams
from agv_core.vehicle.planning_model import N_STATE
from tests.planning.conftest import NORTH, TEST_SETTINGS, corridor_north, l_shape
from tests.planning.scenario_text import with_planner

# Both solvers stop once their KKT error is below tol = 1e-4 (the planner's option). Near a
# regular optimum the cost of such a point differs from the optimal one by the order of that
# error times the cost's scale (J is about 1 here, its terms normalised), so two stops may
# differ by a few 1e-4: 1e-3 of J leaves a factor of about 3 over that.
COST_RTOL = 1e-3
# A phase duration moves the cost by w_t = 0.05 per second: the 1e-3 of J above allows about
# 0.02 s of horizon between two such stops.
T_P_TOL = 0.02  # [s]
VIOLATION_TOL = 1e-4  # constr_viol_tol of the planner's options

CASES = {
    # one phase on the coarse mesh (hp 2 x 4) from 20 m/s
    "corridor at 20 m/s": (PlanningState.first(0.0, 0.0, NORTH, 20.0), [corridor_north()],
                           Goal(0.0, 300.0, approach_deg=90.0), OCPShape(1, 2, 4, 8), {}),
    # two phases on the fine mesh (hp 3 x 5) from 12 m/s: a phase switch inside the horizon
    "L-turn at 12 m/s": (PlanningState.first(0.0, 0.0, NORTH, 12.0), list(l_shape(40.0)),
                         Goal(150.0, 40.0, approach_deg=0.0), OCPShape(2, 3, 5, 8), {}),
    # constant speed: J_x bounds 0, the terminal speed row dropped
    "L-turn at constant 12 m/s": (PlanningState.first(0.0, 0.0, NORTH, 12.0),
                                  list(l_shape(40.0)), Goal(150.0, 40.0, approach_deg=0.0),
                                  OCPShape(2, 3, 5, 8), {"mode": "constant"}),
}  # fmt: skip


def solve_nlp(cache, solver: str, case: str, start=None) -> tuple[dict, dict, dict]:
    """One solve of a case's NLP, posed as the planner poses it, from the cold guess or from
    ``start`` (a primal point): (output, stats, bounds)."""
    state, sequence, goal, shape, overrides = CASES[case]
    s = replace(TEST_SETTINGS, solver=solver, **overrides)
    ocp = cache.ocp(shape)
    origin = (state.x, state.y)
    xi0 = state.xi0(origin, s.mode == "constant")
    floor = s.speed_floor(xi0[3])
    U0 = xi0[3] = max(xi0[3], floor)
    rows = local_padded_rows(sequence, origin, shape.n_lines)
    goal_local = np.array([goal.x - origin[0], goal.y - origin[1]])
    params = OCPParameters(xi0, goal_local, goal.phi_g, rows, s.weights, s.U_threshold, s.R_lidar)
    T_p_min = horizon_floor(U0, float(a_x_min(U0, VehicleParams().envelope)), s)
    bounds = ocp.bounds(OCPBounds(s.mode == "constant", T_p_min, s.T_p_max, s.T_phase_min, floor))
    x0 = ocp.pack(cold_guess(ocp, xi0, rows, goal_local, s).nodes) if start is None else start
    options = tuple(ipopt_dict(s, warm=False).items())
    key = SolverKey(shape, False, options, s.solve_time_cap, s.budget, "SX", "off", solver)
    nlpsol = cache.solver(key)
    out = nlpsol(x0=x0, p=params.vector(), **bounds)
    return {k: np.asarray(v, float).ravel() for k, v in out.items()}, nlpsol.stats(), bounds


def violation(out: dict, bounds: dict) -> float:
    """Largest violation of the original NLP's rows and variable bounds."""
    return max(
        float(np.max(bounds["lbg"] - out["g"])), float(np.max(out["g"] - bounds["ubg"])),
        float(np.max(bounds["lbx"] - out["x"])), float(np.max(out["x"] - bounds["ubx"])), 0.0,
    )  # fmt: skip


@pytest.mark.parametrize("case", list(CASES))
def test_fatrop_and_ipopt_reach_the_same_optimum(cache, case):
    ipopt, ipopt_stats, bounds = solve_nlp(cache, "ipopt", case)
    fatrop, fatrop_stats, _ = solve_nlp(cache, "fatrop", case)
    assert ipopt_stats["return_status"] == "Solve_Succeeded"
    assert fatrop_stats["return_status"] == "Solve_Succeeded"
    assert violation(ipopt, bounds) <= VIOLATION_TOL
    assert violation(fatrop, bounds) <= VIOLATION_TOL
    if fatrop["f"][0] != pytest.approx(ipopt["f"][0], rel=COST_RTOL):
        # two local optima of the nonconvex NLP: each must be one IPOPT itself stays at
        lower = min((ipopt, fatrop), key=lambda out: out["f"][0])
        again, stats, _ = solve_nlp(cache, "ipopt", case, start=lower["x"])
        assert stats["return_status"] == "Solve_Succeeded"
        assert again["f"][0] == pytest.approx(lower["f"][0], rel=COST_RTOL)
        return
    shape = CASES[case][3]
    durations = slice(N_STATE * (shape.n_nodes - 1) + 2 * shape.n_phases * shape.n_col, None)
    T_p = [np.sum(x["x"][durations][: shape.n_phases]) for x in (ipopt, fatrop)]
    assert T_p[1] == pytest.approx(T_p[0], abs=T_P_TOL)


def test_the_planner_executes_a_fatrop_plan_like_an_ipopt_one(cache):
    state, sequence, goal = CASES["L-turn at 12 m/s"][:3]
    plans = [
        Planner(replace(TEST_SETTINGS, solver=solver), cache=cache).plan(state, [sequence], goal)
        for solver in ("ipopt", "fatrop")
    ]
    ipopt, fatrop = (p.candidates[0] for p in plans)
    assert fatrop.converged and fatrop.success and not plans[1].is_fallback, fatrop.status
    assert fatrop.cost == pytest.approx(ipopt.cost, rel=COST_RTOL)
    assert fatrop.max_violation <= 1e-3  # metres of sub-region slack
    # the executed commands agree: speed and steering at the end of t_exec
    for name in ("U", "delta_f"):
        a, b = (p.trajectory.at(0.5, name) for p in plans)
        assert float(b) == pytest.approx(float(a), abs=0.02 * max(1.0, abs(float(a))))


@pytest.mark.parametrize("circles", [(), (0.13, -1.4, -2.93)], ids=["point", "body"])
def test_the_staged_nlp_is_the_original_nlp_reordered(circles):
    """At a point whose copies agree, the staged NLP's cost and rows are the original's, the
    body footprint's rear-circle rows included."""
    shape = OCPShape(n_phases=2, intervals=2, degree=4, n_lines=8, circles=circles)
    ocp = MultiPhaseOCP(shape, VehicleParams())
    staged = StagedOCP(ocp)
    N = shape.n_phases * shape.intervals
    # every stage but the first carries the durations and a boundary state once more
    assert staged.n_v == ocp.n_w + N * (shape.n_phases + N_STATE)
    assert staged.n_g == len(ocp.lbg) + N * (shape.n_phases + N_STATE)
    assert staged.structure.N == N
    assert sum(staged.structure.nx) + sum(staged.structure.nu) == staged.n_v
    rng = np.random.default_rng(3)
    w = rng.uniform(0.5, 2.0, ocp.n_w)
    p = rng.uniform(0.5, 2.0, ocp.n_p)
    original = ca.Function("o", [ocp.nlp["x"], ocp.nlp["p"]], [ocp.nlp["f"], ocp.nlp["g"]])
    stage_form = ca.Function("s", [staged.nlp["x"], staged.nlp["p"]],
                             [staged.nlp["f"], staged.nlp["g"]])  # fmt: skip
    f_o, g_o = (np.asarray(a).ravel() for a in original(w, p))
    v = staged.to_stages(w)
    f_s, g_s = (np.asarray(a).ravel() for a in stage_form(v, p))
    assert f_s[0] == pytest.approx(f_o[0], rel=1e-12)
    np.testing.assert_allclose(g_s[staged.row_of], g_o, rtol=1e-12, atol=1e-12)
    gap_rows = np.setdiff1d(np.arange(staged.n_g), staged.row_of)
    assert len(gap_rows) == N * (shape.n_phases + N_STATE)
    np.testing.assert_array_equal(g_s[gap_rows], 0.0)
    np.testing.assert_array_equal(staged.from_stages(v), w)
    # a copy that disagrees shows in its gap row, with coefficient +1 on the next stage's copy
    v_moved = v.copy()
    start_of_stage_1 = shape.n_phases + staged.structure.nu[0]
    v_moved[start_of_stage_1] += 0.25  # stage 1's copy of the first phase's duration
    g_moved = np.asarray(stage_form(v_moved, p)[1]).ravel()
    assert g_moved[gap_rows[0]] == pytest.approx(0.25)


def test_an_infeasible_ocp_is_a_failed_fatrop_solve(cache):
    """U(T_p) <= 0.5 m/s (Eq. 11) with every planned speed >= 1 m/s (the paper's model's
    floor): no solution. FATROP returns an iterate; the planner must not take it for a plan."""
    settings = replace(TEST_SETTINGS, solver="fatrop", U_threshold=0.5, low_speed_model="none")
    plan = Planner(settings, cache=cache).plan(
        PlanningState.first(0.0, 0.0, NORTH, 20.0),
        [[corridor_north()]],
        Goal(0.0, 300.0, approach_deg=90.0),
    )
    candidate = plan.candidates[0]
    assert not candidate.converged and not candidate.success
    assert candidate.status != "Solve_Succeeded"
    assert plan.is_fallback


def test_a_nan_guess_is_refused_before_fatrop_runs(cache):
    """FATROP's inertia correction has no exit for a NaN matrix: such a start is an error
    (a failed candidate in the planner, ``executor.run_job``), not a call."""
    shape = CASES["corridor at 20 m/s"][3]
    options = tuple(ipopt_dict(TEST_SETTINGS, warm=False).items())
    key = SolverKey(shape, False, options, 1.0, "work", "SX", "off", "fatrop")
    solver = cache.solver(key)
    x0 = np.full(cache.ocp(shape).n_w, np.nan)
    p = np.zeros(cache.ocp(shape).n_p)
    with pytest.raises(ValueError, match="x0 is not finite"):
        solver(x0=x0, p=p)


def test_a_fatrop_solve_counts_its_iterations_against_the_work_budget(cache):
    """A capped FATROP solve stops at the iterations the work model allows for its cap (the
    max_iter an IPOPT solve of the same NLP gets) and the step spends their work."""
    cap = 0.02
    state, sequence, goal = CASES["L-turn at 12 m/s"][:3]
    settings = replace(TEST_SETTINGS, solver="fatrop", solve_time_cap=cap)
    candidate = Planner(settings, cache=cache).plan(state, [sequence], goal).candidates[0]
    n = candidate.solution.shape.n_variables
    # 332 variables (docs/planner.md): (0.02 - 0.0019) / (0.00016 + 332 * 7e-6) = 7.3
    assert n == 332
    assert iterations_within(n, cap) == 7
    assert candidate.iterations == 7
    assert candidate.status == "Maximum_Iterations_Exceeded"
    assert candidate.work_s == pytest.approx(solve_work(n, 7))
    assert candidate.work_s <= cap


def test_fatrop_solves_are_repeatable(cache):
    (a, _, _), (b, _, _) = (solve_nlp(cache, "fatrop", "L-turn at 12 m/s") for _ in range(2))
    np.testing.assert_array_equal(a["x"], b["x"])
    assert a["f"][0] == b["f"][0]


def test_the_solver_cache_is_keyed_by_solver(cache):
    _, ipopt, _ = solve_nlp(cache, "ipopt", "corridor at 20 m/s")
    _, fatrop, _ = solve_nlp(cache, "fatrop", "corridor at 20 m/s")
    assert "fatrop_return_flag" in fatrop and "fatrop_return_flag" not in ipopt
    builds = cache.builds
    solve_nlp(cache, "ipopt", "corridor at 20 m/s")
    solve_nlp(cache, "fatrop", "corridor at 20 m/s")
    assert cache.builds == builds


def test_the_solver_setting_is_validated():
    assert PlannerSettings(solver="fatrop").solver == "fatrop"
    with pytest.raises(ValueError, match=r"solver must be 'ipopt' or 'fatrop', got 'knitro'"):
        PlannerSettings(solver="knitro")
    with pytest.raises(ValueError, match=r"'fatrop' needs budget 'work'"):
        PlannerSettings(solver="fatrop", budget="wall")


def test_a_scenario_file_selects_the_solver_and_refuses_an_unknown_one():
    scenario = parse(with_planner("solver", '"fatrop"'))
    assert scenario.planner_settings().solver == "fatrop"
    with pytest.raises(ScenarioError, match=r"planner.*solver.*'ipopt' or 'fatrop'.*'snopt'"):
        parse(with_planner("solver", '"snopt"'))
