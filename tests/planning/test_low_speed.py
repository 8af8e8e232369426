"""OCPs at walking speed: the blended planning model (``low_speed_model``) against the paper's.

The planner's own caps (``PlannerSettings()``: the work budget) are used, not the generous test
caps: what is checked is that these OCPs converge within what a replan may spend.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from agv_core.planning import (
    ConvexRegion,
    Goal,
    Planner,
    PlannerSettings,
    PlanningState,
    SolverCache,
)
from agv_core.planning.budget import iterations_within
from agv_core.planning.candidates import far_lines, solver_key
from agv_core.planning.halfplanes import local_padded_rows
from agv_core.planning.ocp import OCPBounds, OCPParameters, OCPShape, stop_distance
from agv_core.planning.settings import horizon_floor
from agv_core.planning.stoplines import heading_weights
from agv_core.planning.warmstart import cold_guess
from agv_core.vehicle.envelope import a_x_min
from agv_core.vehicle.params import VehicleParams
from agv_core.vehicle.planning_model import LowSpeedBlend
from tests.planning.conftest import NORTH

P = VehicleParams()
BLEND = LowSpeedBlend()
SETTINGS = PlannerSettings()


def tight_corner(x_end: float) -> tuple[ConvexRegion, ConvexRegion]:
    """A 6 m lane north (|x| <= 3) and, from y = 6 to 12, a 6 m lane east that is closed at
    x = x_end: a right turn of about 9 m radius into a pocket."""
    north = ConvexRegion.from_rows([(1, 0, 3), (-1, 0, 3), (0, -1, 5), (0, 1, 12)])
    east = ConvexRegion.from_rows([(0, -1, -6), (0, 1, 12), (-1, 0, 3), (1, 0, x_end)])
    return north, east


def plan_corner(model: str, U0: float, x_end: float = 8.0):
    settings = replace(SETTINGS, low_speed_model=model)
    plan = Planner(settings, VehicleParams()).plan(
        PlanningState.first(0.0, 0.0, NORTH, U0),
        [list(tight_corner(x_end))],
        Goal(80.0, 9.0, approach_deg=0.0),
        closed=[True],
    )
    return plan.candidates[0]


@pytest.mark.parametrize("U0", [0.5, 1.0, 2.0])
def test_a_tight_turn_into_a_pocket_converges_from_walking_speed(U0):
    c = plan_corner("kinematic", U0)
    assert c.success and c.converged, c.status
    X = c.solution.states(np.linspace(0.0, c.solution.T_p, 3001))
    x, psi, U, delta = X[0], X[2], X[3], X[6]
    # It starts at the measured speed (not raised to 1 m/s) and turns east into the pocket.
    assert U[0] == pytest.approx(U0)
    assert psi[-1] < math.radians(60.0) and x[-1] > 3.0
    # At the nodes where U <= U_low the plan is the kinematic bicycle's, with no slip at either
    # axle: r = U tan(delta_f)/L (the rear axle turns on a radius L/tan(delta_f)) and V = L_r r,
    # to the collocation error (r_k peaks at 0.06 rad/s here).
    nodes = c.solution.nodes.X
    slow = nodes[3] <= BLEND.U_low
    assert slow.sum() >= 4
    r_k = nodes[3, slow] * np.tan(nodes[6, slow]) / P.wheelbase
    np.testing.assert_allclose(nodes[5, slow], r_k, atol=4e-3)
    np.testing.assert_allclose(nodes[4, slow], P.L_r * r_k, atol=1e-3)
    assert np.max(np.abs(delta)) <= P.delta_max + 1e-6


def test_with_the_papers_model_a_dead_end_shorter_than_the_horizon_floor_is_infeasible():
    """With ``low_speed_model`` "none" plans keep 1 m/s (the paper's model's floor) for at
    least the horizon floor at walking speed, 0.9 T_p_max = 9 s: 9 m, and the lane ends 6 m
    ahead. The end must also keep the stopping distance from it (Eq. 10 with b = 0.5 x
    3.559 m/s^2: 1/(2 b) + b/(2 J_max) = 0.459 m at 1 m/s), so the plan's end slack is at least
    9 - 6 + 0.459 = 3.459 m. The blended model brakes to U_floor = 0.1 m/s and ends short of
    the lane's end."""
    dead_end = ConvexRegion.from_rows([(1, 0, 3), (-1, 0, 3), (0, -1, 5), (0, 1, 6)])
    out = {}
    for model in ("none", "kinematic"):
        plan = Planner(replace(SETTINGS, low_speed_model=model), VehicleParams()).plan(
            PlanningState.first(0.0, 0.0, NORTH, 1.0),
            [[dead_end]],
            Goal(0.0, 80.0, approach_deg=90.0),
            closed=[True],
        )
        out[model] = plan.candidates[0]
    b = SETTINGS.stop_decel_share * -a_x_min(0.0, P.envelope)
    assert not out["none"].success
    assert out["none"].max_violation == pytest.approx(9.0 - 6.0 + stop_distance(1.0, b, P.J_max),
                                                      abs=0.01)  # fmt: skip
    blended = out["kinematic"]
    assert blended.success, blended.status
    end = blended.solution.states(np.array([blended.solution.T_p]))[:, 0]
    assert end[1] <= 6.0 and end[3] <= 0.2


def solve_at_floor(cache, model: str, U0: float, U_floor: float) -> tuple[dict, dict]:
    """The tight corner's OCP posed as the planner poses a cold solve, with the paper's model
    or the blend and the lowest planned speed ``U_floor`` (the planner keeps 1 m/s for the
    paper's model, ``PlannerSettings.speed_floor``; here it is let down to see why)."""
    s = SETTINGS
    shape = OCPShape(2, s.intervals, s.degree, s.max_lines, low_speed=model)
    ocp = cache.ocp(shape)
    state = PlanningState.first(0.0, 0.0, NORTH, U0)
    xi0 = state.xi0((0.0, 0.0), False)
    rows = local_padded_rows(list(tight_corner(8.0)), (0.0, 0.0), shape.n_lines)
    goal = np.array([80.0, 9.0])
    stop = heading_weights(far_lines(rows[-1]), rows[-1], NORTH)
    params = OCPParameters(xi0, goal, 0.0, rows, s.weights, s.U_threshold, s.R_lidar, stop,
                           s.stop_decel_share * -a_x_min(0.0, P.envelope))  # fmt: skip
    T_p_min = horizon_floor(U0, float(a_x_min(U0, P.envelope)), s)
    bounds = ocp.bounds(OCPBounds(False, T_p_min, s.T_p_max, s.T_phase_min, U_floor))
    x0 = ocp.pack(cold_guess(ocp, xi0, rows, goal, s).nodes)
    key = solver_key(s, shape, warm=False, symbolic="SX")
    nlpsol = cache.solver(key)
    out = nlpsol(x0=x0, p=params.vector(), **bounds)
    return {k: np.asarray(v, float).ravel() for k, v in out.items()}, nlpsol.stats()


def test_below_1_m_s_the_papers_model_exceeds_a_replans_iterations_and_the_blend_does_not():
    """Why the paper's model keeps 1 m/s: let down to 0.1 m/s its OCP from 0.5 m/s hits the
    cold cap of a two-phase solve (79 iterations, docs/planner.md); the blended model's
    converges well within it."""
    cache = SolverCache(P)
    cap = iterations_within(OCPShape(2, 3, 5, 8).n_variables, SETTINGS.solve_time_cap)
    _, paper = solve_at_floor(cache, "none", 0.5, 0.1)
    _, blended = solve_at_floor(cache, "kinematic", 0.5, 0.1)
    assert paper["iter_count"] == cap and not paper["success"]
    assert blended["success"] and blended["iter_count"] < cap / 2


def test_from_walking_speed_the_wheels_turn_faster_than_the_papers_s_max():
    """A step that starts below U_high = 4 m/s with the blend may steer at up to
    ``walking_steer_rate_deg`` (20 deg/s, Eq. 7's bound in place of the truck's 5 deg/s): from
    3 m/s into the tight corner its plan steers faster than 5 deg/s at some node; the paper's
    model keeps 5 deg/s."""
    s_walk = math.radians(SETTINGS.walking_steer_rate_deg)
    blended, paper = plan_corner("kinematic", 3.0), plan_corner("none", 3.0)
    assert blended.success and paper.success
    s_f = {name: c.solution.nodes.Z[0] for name, c in (("blend", blended), ("paper", paper))}
    assert np.max(np.abs(s_f["blend"])) <= s_walk + 1e-6
    assert np.max(np.abs(s_f["blend"])) > 1.5 * P.s_max
    assert np.max(np.abs(s_f["paper"])) <= P.s_max + 1e-6


def test_the_steering_rate_bound_follows_the_start_speed_and_the_model():
    assert SETTINGS.steer_rate(3.9, P) == pytest.approx(math.radians(20.0))
    assert SETTINGS.steer_rate(4.0, P) == P.s_max
    assert replace(SETTINGS, low_speed_model="none").steer_rate(0.5, P) == P.s_max
