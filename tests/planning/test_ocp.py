"""The multi-phase OCP (paper Eq. 1-13, cost Eq. 26-31) on hand-made sub-regions.

Region and load checks use a fine resampling of the collocation polynomials, not only the nodes.
"""

from dataclasses import replace

import numpy as np
import pytest

from agv_core.planning import Goal, Planner, PlanningState, Weights
from agv_core.planning.halfplanes import violation
from agv_core.vehicle.envelope import a_x_max, a_x_min
from agv_core.vehicle.params import VehicleParams
from agv_core.vehicle.planning_model import loads
from tests.planning.conftest import NORTH, TEST_SETTINGS, corridor_north, l_shape

P = VehicleParams()
# Between nodes the polynomials may leave a sub-region slightly (measured: 2 cm with 15 LGR
# points per phase; the regions' 0.5 m safety buffer covers it) and dip below the rear
# load floor (measured 7 N; the load model itself is only 5 % accurate, paper Fig. 9).
REGION_TOLERANCE = 0.15  # [m]
LOAD_TOLERANCE = 25.0  # [N]


def plan_corridor(cache, settings=TEST_SETTINGS, U0=20.0):
    planner = Planner(settings, cache=cache)
    plan = planner.plan(PlanningState.first(0.0, 0.0, NORTH, U0), [[corridor_north()]],
                        Goal(0.0, 300.0, approach_deg=90.0))  # fmt: skip
    return plan.candidates[0]


def fine(solution, start, end, n=2001):
    return solution.states(np.linspace(start, end, n))


def test_straight_corridor_ends_in_range_below_the_threshold_and_speeds_up(cache):
    c = plan_corridor(cache)
    assert c.success, c.status
    X = fine(c.solution, 0.0, c.solution.T_p)
    # Eq. (12): the whole plan stays within R_lidar = 100 m of the start.
    assert np.max(np.hypot(X[0], X[1])) <= 100.0 + 1e-3
    # Eq. (11): the terminal speed respects U_threshold = 20 m/s.
    assert X[3, -1] <= 20.0 + 1e-4
    # The paper's variable-speed plan speeds up while allowed (20 -> about 22 m/s in Fig. 13b)...
    assert X[3].max() > 20.3
    # ...so it covers the 100 m range faster than holding 20 m/s would (5 s).
    assert np.hypot(X[0, -1], X[1, -1]) == pytest.approx(100.0, abs=0.5)
    assert c.solution.T_p < 100.0 / 20.0 - 0.02
    # The acceleration stays inside the envelope of Eq. (24)-(25) everywhere.
    assert np.all(X[7] <= a_x_max(X[3], P.envelope) + 1e-3)
    assert np.all(X[7] >= a_x_min(X[3], P.envelope) - 1e-3)
    assert np.all(np.abs(X[0]) <= 5.0 + REGION_TOLERANCE)


def test_lowering_u_threshold_lowers_the_terminal_speed(cache):
    high = plan_corridor(cache)
    low = plan_corridor(cache, replace(TEST_SETTINGS, U_threshold=15.0))
    assert high.success and low.success
    U_end_low = low.solution.states(np.array([low.solution.T_p]))[3, 0]
    U_end_high = high.solution.states(np.array([high.solution.T_p]))[3, 0]
    assert U_end_low <= 15.0 + 1e-4
    assert U_end_low < U_end_high - 4.0


def test_raising_w_t_shortens_the_horizon(cache):
    default = plan_corridor(cache)
    hurried = plan_corridor(cache, replace(TEST_SETTINGS, weights=Weights(w_t=0.5)))
    assert default.success and hurried.success
    assert hurried.solution.T_p < default.solution.T_p - 1.0
    # The floor of Eq. (13) still holds: executed 0.5 s + stopping distance at 20 m/s,
    # 0.5 + 20 / (2 * 4.34) = 2.80 s (a_x,min(20) = -4.34 m/s^2, docs/vehicle.md, "Parameters").
    assert hurried.solution.T_p >= 2.80 - 0.01


def test_constant_speed_mode_keeps_u_constant_and_steers_only(cache):
    settings = replace(TEST_SETTINGS, mode="constant", U_threshold=10.0)
    planner = Planner(settings, cache=cache)
    plan = planner.plan(PlanningState.first(0.0, 0.0, NORTH, 12.0), [list(l_shape(60.0))],
                        Goal(150.0, 40.0, approach_deg=0.0))  # fmt: skip
    c = plan.candidates[0]
    assert c.success, c.status
    X = fine(c.solution, 0.0, c.solution.T_p)
    # U is fixed at its initial value; U_threshold does not apply (12 > 10 m/s).
    np.testing.assert_allclose(X[3], 12.0, atol=1e-6)
    np.testing.assert_allclose(X[7], 0.0, atol=1e-6)
    np.testing.assert_allclose(c.solution.nodes.Z[1], 0.0, atol=1e-9)
    # ...and it steers: the heading turns towards the east (psi falls from 90 deg).
    assert X[2, -1] < NORTH - 0.5


@pytest.mark.parametrize(("intervals", "degree"), [(1, 15), (3, 5)])
def test_l_shaped_corridor_stays_in_each_phase_region_with_rear_loads_above_threshold(
    cache, intervals, degree
):
    north, east = l_shape(40.0)
    settings = replace(TEST_SETTINGS, intervals=intervals, degree=degree,
                       weights=Weights(w_I1=0.0))  # fmt: skip
    plan = Planner(settings, cache=cache).plan(
        PlanningState.first(0.0, 0.0, NORTH, 12.0),
        [[north, east]],
        Goal(150.0, 30.0, approach_deg=0.0),
    )
    c = plan.candidates[0]
    assert c.success, c.status
    sol = c.solution
    T_1 = sol.nodes.phase_ends[0]
    X1, X2 = fine(sol, 0.0, T_1), fine(sol, T_1, sol.T_p)
    assert np.max(violation(north, X1[0], X1[1])) <= REGION_TOLERANCE
    assert np.max(violation(east, X2[0], X2[1])) <= REGION_TOLERANCE
    # The switch point lies in both sub-regions (the phases share that node).
    switch = X2[:2, 0]
    assert violation(north, *switch)[0] <= 1e-4 and violation(east, *switch)[0] <= 1e-4
    # The truck really turned into phase 2's region: it ends far east, heading east-ish.
    assert X2[0, -1] > 40.0 and abs(X2[2, -1]) < 0.8
    # Eq. (23): rear loads >= F_z,threshold = 1000 N between nodes too...
    F = loads(np.hstack((X1, X2)), P)
    assert min(F.F_zrl.min(), F.F_zrr.min()) >= 1000.0 - LOAD_TOLERANCE
    # ...and the constraint is what holds them there: without I1 it binds at a node.
    F_nodes = loads(sol.nodes.X, P)
    assert min(F_nodes.F_zrl.min(), F_nodes.F_zrr.min()) <= 1000.0 + 5.0


def test_the_i1_penalty_keeps_rear_loads_away_from_the_threshold(cache):
    north, east = l_shape(40.0)
    plan = Planner(TEST_SETTINGS, cache=cache).plan(
        PlanningState.first(0.0, 0.0, NORTH, 12.0),
        [[north, east]],
        Goal(150.0, 30.0, approach_deg=0.0),
    )
    c = plan.candidates[0]
    assert c.success
    X = fine(c.solution, 0.0, c.solution.T_p)
    F = loads(X, P)
    # tanh(-(F - a)/b) with a = 1300 N, b = 100 N costs little above about 1500 N (Eq. 29).
    assert min(F.F_zrl.min(), F.F_zrr.min()) > 1300.0
