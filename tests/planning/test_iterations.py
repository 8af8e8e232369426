"""IPOPT iterations: the warm start of the executed plan and the termination options.

A warm start (the previous optimum shifted by t_exec, its multipliers, mu_init 1e-5) begins near
the new optimum, so it needs fewer iterations than a cold start, which walks the barrier path
from mu_init 0.1 (docs/decisions.md). Looser optimality and complementarity tolerances end the
same barrier path earlier, never later, and keep the constraint rows to ``constr_viol_tol``.
"""

from dataclasses import replace

import pytest

from agv_core.planning import Goal, Planner, PlanningState
from agv_core.planning.candidates import SUCCESS_STATUSES
from agv_core.planning.settings import default_ipopt_options
from tests.planning.conftest import NORTH, TEST_SETTINGS, l_shape

GOAL_EAST = Goal(150.0, 30.0, approach_deg=0.0)
LOOSE = {"tol": 1e-3, "compl_inf_tol": 1e-3, "barrier_tol_factor": 100.0}


def second_step(planner: Planner) -> tuple[PlanningState, list]:
    """Plan the L-turn at 12 m/s, then the state where that plan puts the truck at t_exec."""
    sequence = list(l_shape(40.0))
    first = planner.plan(PlanningState.first(0.0, 0.0, NORTH, 12.0), [sequence], GOAL_EAST)
    assert first.best is not None and first.best.converged
    t = planner.settings.t_exec
    names = ("x", "y", "psi", "U", "V", "r")
    at = [float(first.trajectory.at(t, k)) for k in names]
    return PlanningState.measured(*at, first), sequence


def test_a_warm_start_of_the_shifted_plan_needs_fewer_iterations_than_a_cold_start(cache):
    warm_planner = Planner(TEST_SETTINGS, cache=cache)
    state, sequence = second_step(warm_planner)
    warm = warm_planner.plan(state, [sequence], GOAL_EAST).candidates[0]
    cold_planner = Planner(replace(TEST_SETTINGS, warm_start=False), cache=cache)
    cold = cold_planner.plan(state, [sequence], GOAL_EAST).candidates[0]
    assert (warm.initial_guess, cold.initial_guess) == ("shifted", "polyline")
    assert warm.converged and cold.converged
    assert warm.iterations < cold.iterations
    # The same OCP: both reach the same optimum (to IPOPT's tolerance, tol 1e-4).
    assert warm.cost == pytest.approx(cold.cost, rel=1e-3)


def test_looser_termination_ends_the_barrier_path_earlier_and_keeps_the_optimum(cache):
    tight = default_ipopt_options() | {"tol": 1e-4, "compl_inf_tol": 1e-4}
    loose = default_ipopt_options() | LOOSE
    planner = Planner(TEST_SETTINGS, cache=cache)
    results = {}
    for name, options in (("tight", tight), ("loose", loose)):
        planner.settings = replace(TEST_SETTINGS, warm_start=False, ipopt=tuple(options.items()))
        planner.reset()
        state, sequence = second_step(Planner(TEST_SETTINGS, cache=cache))
        results[name] = planner.plan(state, [sequence], GOAL_EAST).candidates[0]
    t, lo = results["tight"], results["loose"]
    assert t.status in SUCCESS_STATUSES and lo.status in SUCCESS_STATUSES
    assert lo.iterations <= t.iterations
    # To first order a KKT point's cost exceeds the optimum's by the sum of its
    # complementarity products, each at most compl_inf_tol: one per bound and inequality row.
    ocp = cache.ocp(t.solution.shape)
    products = ocp.n_w + ocp.nlp["g"].numel()
    assert lo.cost >= t.cost - 1e-3 * abs(t.cost)
    assert lo.cost - t.cost <= LOOSE["compl_inf_tol"] * products
