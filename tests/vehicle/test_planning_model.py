"""The 3-DoF planning model and its parts against numbers from the paper and from physics."""

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from agv_core.vehicle.envelope import a_x_max, a_x_min
from agv_core.vehicle.params import AccelEnvelope, PacejkaLateral, VehicleParams
from agv_core.vehicle.planning_model import casadi_function, rhs
from agv_core.vehicle.tire import lateral_force

P = VehicleParams()


def test_static_loads_are_the_published_ones_and_sum_to_the_weight():
    assert (P.F_zf0, P.F_zr0) == (13680.0, 12696.0)  # the authors' parameter table
    assert P.F_zf0 + P.F_zr0 == pytest.approx(2688.7 * 9.81, rel=1e-5)


def test_balanced_loads_split_the_weight_in_the_ratio_of_the_axle_distances():
    front, rear = P.balanced_axle_loads()
    assert front + rear == pytest.approx(2688.7 * 9.81, rel=1e-12)
    assert front * 1.5775 == pytest.approx(rear * 1.7245, rel=1e-12)  # no moment about the CG


def test_static_loads_that_miss_the_weight_are_refused():
    with pytest.raises(ValueError, match=r"F_zf0 \+ F_zr0 .* must equal M g"):
        replace(P, M=3200.0)


def test_model_tire_loads_at_rest_are_the_static_ones():
    _, F_z = casadi_function(P)([0, 0, 0, 10.0, 0, 0, 0, 0], [0, 0])
    np.testing.assert_allclose(
        np.array(F_z).ravel(), [P.F_zf0 / 2, P.F_zf0 / 2, P.F_zr0 / 2, P.F_zr0 / 2], rtol=1e-12
    )


@pytest.mark.parametrize(("F_z", "stiffness"), [(13680.0, -84e3), (12696.0, -78e3)])
def test_tire_peak_ratio_and_cornering_stiffness(F_z, stiffness):
    tire = PacejkaLateral()
    alpha = np.linspace(-0.6, 0.6, 240001)
    force = lateral_force(alpha, F_z, tire)
    assert np.max(np.abs(force)) / F_z == pytest.approx(0.785, rel=0.02)
    h = 1e-6
    slope = (lateral_force(h, F_z, tire) - lateral_force(-h, F_z, tire)) / (2 * h)
    assert slope == pytest.approx(stiffness, rel=0.02)


def test_tire_force_opposes_slip_and_vanishes_at_zero_slip():
    tire = PacejkaLateral()
    assert lateral_force(0.0, 6000.0, tire) == 0.0
    assert lateral_force(0.05, 6000.0, tire) < 0 < lateral_force(-0.05, 6000.0, tire)


def test_tire_for_half_the_axle_is_half_the_axle_force():
    tire = PacejkaLateral()
    alpha = np.linspace(-0.3, 0.3, 13)
    np.testing.assert_allclose(
        2 * lateral_force(alpha, 6000.0, tire.scaled(0.5)), lateral_force(alpha, 12000.0, tire)
    )


@pytest.mark.parametrize(
    ("U", "upper", "lower"), [(0.0, 3.08, -3.56), (20.0, 0.98, -4.34), (29.0, 0.64, -4.67)]
)
def test_acceleration_envelope_matches_the_table(U, upper, lower):
    env = AccelEnvelope()
    assert a_x_max(U, env) == pytest.approx(upper, abs=0.006)
    assert a_x_min(U, env) == pytest.approx(lower, abs=0.006)


def _steady_state(p: VehicleParams, U: float, delta: float) -> np.ndarray:
    f = casadi_function(p)

    def ode(_t, s):
        xi = [0, 0, 0, U, s[0], s[1], delta, 0]
        d = np.array(f(xi, [0, 0])[0]).ravel()
        return [d[4], d[5]]

    sol = solve_ivp(ode, (0, 20), [0.0, 0.0], rtol=1e-10, atol=1e-12)
    return sol.y[:, -1]


def test_steady_yaw_rate_gain_matches_the_linear_bicycle_model():
    U, delta = 10.0, math.radians(0.5)
    _, r = _steady_state(P, U, delta)
    # Linear bicycle model with the axle cornering stiffnesses of docs/vehicle.md (magnitudes).
    C_f = -P.tire.PKY1 * P.tire.FZ0 * math.sin(2 * math.atan(P.F_zf0 / (P.tire.PKY2 * P.tire.FZ0)))
    C_r = -P.tire.PKY1 * P.tire.FZ0 * math.sin(2 * math.atan(P.F_zr0 / (P.tire.PKY2 * P.tire.FZ0)))
    L = P.L_f + P.L_r
    K_us = P.M / L * (P.L_r / C_f - P.L_f / C_r)
    gain = U / (L + K_us * U**2)
    assert r / delta == pytest.approx(gain, rel=0.03)


def test_straight_run_stays_straight():
    f = casadi_function(P)
    xi = np.array([0, 0, 0.3, 15.0, 0, 0, 0, 0])
    dt = 0.01
    for _ in range(1000):
        xi = xi + dt * np.array(f(xi, [0, 0])[0]).ravel()
    heading = np.array([math.cos(0.3), math.sin(0.3)])
    lateral = -xi[0] * heading[1] + xi[1] * heading[0]
    assert abs(lateral) < 1e-9 and abs(xi[5]) < 1e-12
    assert xi[0] * heading[0] + xi[1] * heading[1] == pytest.approx(150.0, rel=1e-9)


def test_numpy_and_casadi_right_hand_sides_agree():
    xi = [3.0, -2.0, 0.4, 12.0, 0.3, 0.1, 0.05, 0.5]
    zeta = [0.01, -0.2]
    np.testing.assert_allclose(
        rhs(np.array(xi), np.array(zeta), P), np.array(casadi_function(P)(xi, zeta)[0]).ravel()
    )


@pytest.mark.parametrize(
    ("field", "value"), [("M", -1.0), ("I_zz", float("nan")), ("L_f", 0.0), ("U_max", math.inf)]
)
def test_bad_parameters_are_refused_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        replace(P, **{field: value})


def test_bad_tire_coefficient_is_refused():
    with pytest.raises(ValueError, match="PKY1"):
        PacejkaLateral(PKY1=10.0)
