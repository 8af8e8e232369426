"""The braking fallback keeps the rear tires loaded (paper Eq. 23) when it can."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from agv_core.planning import PlannerSettings, PlanningState
from agv_core.planning.fallback import braking_trajectory, rear_load, straight_braking
from agv_core.planning.footprint import body_circles
from agv_core.planning.halfplanes import ConvexRegion
from agv_core.planning.plan import Trajectory
from agv_core.planning.room import BrakingRoom, leaving
from agv_core.vehicle.envelope import a_x_min
from agv_core.vehicle.params import VehicleParams
from agv_core.vehicle.planning_model import rhs

P = VehicleParams()
SETTINGS = PlannerSettings()


def _steady_turn(U: float, delta_f: float) -> tuple[PlanningState, float]:
    """The planning model (Eq. 14) held at speed U and wheel angle delta_f until it settles;
    the state and its lateral acceleration U r."""
    xi0 = np.array([0.0, 0.0, 0.0, U, 0.0, 0.0, delta_f, 0.0])
    end = solve_ivp(lambda t, xi: rhs(xi, np.zeros(2), P), (0.0, 15.0), xi0, rtol=1e-8).y[:, -1]
    state = PlanningState.first(0.0, 0.0, float(end[2]), U, float(end[4]), float(end[5]), delta_f)
    return state, U * float(end[5])


def _inner_rear_load(a_y: float, braking: float) -> float:
    """Eq. (17)-(21) at steady acceleration: F_zr0 / 2 - K_zx b / 2 - K_zyr |a_y|."""
    return P.F_zr0 / 2 - P.K_zx * braking / 2 - P.K_zyr * abs(a_y)


def test_braking_in_a_turn_at_speed_eases_off_so_the_inner_rear_tire_stays_loaded():
    state, a_y = _steady_turn(23.0, 0.03)
    full = abs(float(a_x_min(23.0, P.envelope)))
    # A turn the rear tires carry when coasting, but not under full braking (Eq. 23):
    assert _inner_rear_load(a_y, 0.0) > P.F_z_threshold > _inner_rear_load(a_y, full)
    hard = braking_trajectory(state, P, 6.0, share=1.0)
    assert rear_load(hard) < P.F_z_threshold
    plan = straight_braking(state, P, SETTINGS)
    assert rear_load(plan) >= P.F_z_threshold
    assert plan.U[-1] < state.U - 5.0  # it still brakes
    assert plan.a_x.min() > -full + 0.5  # but not fully


def test_braking_from_a_straight_line_is_full_braking():
    state = PlanningState.first(0.0, 0.0, 0.0, 23.0)
    full = float(a_x_min(23.0, P.envelope))
    # Eq. (17)-(21): full braking alone leaves the rear tires well loaded.
    assert _inner_rear_load(0.0, -full) > P.F_z_threshold
    plan = straight_braking(state, P, SETTINGS)
    assert rear_load(plan) >= P.F_z_threshold
    assert plan.a_x.min() == pytest.approx(full, abs=0.1)
    assert plan.U[-1] < 1.0


def test_a_braking_plan_comes_to_rest_and_stays_there():
    """Below U_STOPPED the braking plan stops (the planning model is singular at standstill):
    before, it held 0.47 m/s, and a truck the OCP had brought slowly up to a wall crept on
    into it under the fallback."""
    plan = braking_trajectory(PlanningState.first(0.0, 0.0, 0.0, 1.2), P, 3.0, path=None)
    rest = plan.U <= 0.5
    assert rest.any() and plan.U[-1] == pytest.approx(P.U_min)
    assert np.ptp(plan.x[rest]) < 1e-9 and np.ptp(plan.y[rest]) < 1e-9


def test_a_standing_truck_brakes_in_place_with_its_static_rear_loads():
    """From U = 0 (a truck stopped, e.g. by a moving obstacle that runs into it) the plan
    stands still and its rear tires carry their static share, F_zr0 / 2 each (Eq. 17-18 at
    rest), with no division by U = 0 in Eq. (14)."""
    with np.errstate(all="raise"):
        plan = straight_braking(PlanningState.first(3.0, 1.0, 0.2, 0.0), P, SETTINGS)
    assert np.ptp(plan.x) < 1e-9 and np.ptp(plan.y) < 1e-9
    assert np.allclose(plan.F_zrl, P.F_zr0 / 2) and np.allclose(plan.F_zrr, P.F_zr0 / 2)


BOX = ConvexRegion.from_rows([(1, 0, 40.0), (-1, 0, 0.0), (0, 1, 1.0), (0, -1, 1.0)])  # x 0-40


def _track(x, y, psi) -> Trajectory:
    """A hand-made trajectory through the poses (x, y, psi), one a second."""
    x, y, psi = (np.asarray(v, float) for v in (x, y, psi))
    zero = np.zeros_like(x)
    return Trajectory(np.arange(len(x), dtype=float), x, y, psi, *[zero] * 7)


def test_the_body_circles_ahead_of_the_start_line_must_stay_in_the_region():
    """|y| <= 1 m: the front axle point runs down the middle; at t = 2 s the truck has turned
    0.5 rad on the spot, so its rearmost circle (centre d = front_overhang - 5 L / 6 ahead of
    the point) is |d| sin 0.5 off the axis. At t = 0 the rear circles lie behind the start line
    (and behind x = 0, out of the box): not checked."""
    room = BrakingRoom.of([BOX])
    track = _track([1.0, 10.0, 20.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.5])
    assert leaving(track, room, ()) == (math.inf, 0.0)
    offsets = body_circles(P, 3).offsets
    rear = P.front_overhang - 5.0 * P.length / 6.0
    assert 1.0 + rear < 0.0 < 10.0 + rear and abs(rear) * math.sin(0.5) > 1.0
    at, excess = leaving(track, room, offsets)
    assert at == 2.0
    assert excess == pytest.approx(abs(rear) * math.sin(0.5) - 1.0)


def test_a_plan_that_starts_out_of_the_region_leaves_it_at_once_as_far_as_it_gets():
    """|y| <= 1 m: a start 0.3 m out (y = 1.3) leaves at t = 0, by the farthest of its points;
    one down the middle that swerves to y = 1.6 at t = 2 s leaves then, by 0.6 m."""
    room = BrakingRoom.of([BOX])
    x = [1.0, 10.0, 20.0]
    assert leaving(_track(x, [1.3, 1.3, 1.0], [0.0] * 3), room, ()) == (0.0, pytest.approx(0.3))
    assert leaving(_track(x, [0.0, 0.0, 1.6], [0.0] * 3), room, ()) == (2.0, pytest.approx(0.6))
    assert leaving(_track([1.0], [0.0], [0.0]), BrakingRoom.of([]), ()) == (0.0, math.inf)
