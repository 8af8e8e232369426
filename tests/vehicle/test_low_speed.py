"""The planning model at walking speed: the kinematic bicycle blended into paper Eq. (14)."""

import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from agv_core.vehicle.params import VehicleParams
from agv_core.vehicle.planning_model import (
    N_CONTROL,
    N_STATE,
    LowSpeedBlend,
    blend_weight,
    casadi_function,
    low_speed_blend,
    rhs,
)

P = VehicleParams()
BLEND = LowSpeedBlend()


def _random_states(rng: np.random.Generator, n: int, U_lo: float, U_hi: float) -> np.ndarray:
    """n states with U in [U_lo, U_hi] and the rest spread over what a plan visits."""
    lo = [-50, -50, -4, U_lo, -2, -1, -P.delta_max, -6]
    hi = [50, 50, 4, U_hi, 2, 1, P.delta_max, 4]
    return rng.uniform(lo, hi, size=(n, N_STATE))


def _symbolic(blend):
    xi, zeta = ca.SX.sym("xi", N_STATE), ca.SX.sym("zeta", N_CONTROL)
    f = rhs(xi, zeta, P, blend)
    v = ca.vertcat(xi, zeta)
    lam = ca.SX.sym("lam", N_STATE)
    return ca.Function(
        "f", [xi, zeta, lam], [f, ca.jacobian(f, v), ca.hessian(ca.dot(lam, f), v)[0]]
    )


def test_from_u_high_on_the_blended_model_is_the_papers_to_the_bit():
    """xi', the four tire loads and the Jacobian of xi' at 2000 random states from U_high on."""
    rng = np.random.default_rng(7)
    states = _random_states(rng, 2000, BLEND.U_high, P.U_max)
    states[0, 3] = BLEND.U_high  # the edge itself
    controls = rng.uniform([-P.s_max, -P.J_max], [P.s_max, P.J_max], size=(2000, N_CONTROL))
    paper, blended = casadi_function(P), casadi_function(P, BLEND)
    jac_paper, jac_blended = (_symbolic(b).slice("j", [0, 1], [1]) for b in (None, BLEND))
    for xi, zeta in zip(states, controls, strict=True):
        for a, b in zip(paper(xi, zeta), blended(xi, zeta), strict=True):
            assert np.array_equal(np.array(a), np.array(b))
        assert np.array_equal(np.array(jac_paper(xi, zeta)), np.array(jac_blended(xi, zeta)))
        assert np.array_equal(rhs(xi, zeta, P), rhs(xi, zeta, P, BLEND))


def test_below_u_high_the_blend_changes_the_lateral_rows_only():
    xi = np.array([1.0, 2.0, 0.3, 2.0, 0.1, 0.05, 0.2, 0.4])
    zeta = np.array([0.02, 0.5])
    paper, blended = rhs(xi, zeta, P), rhs(xi, zeta, P, BLEND)
    np.testing.assert_array_equal(paper[[0, 1, 2, 3, 6, 7]], blended[[0, 1, 2, 3, 6, 7]])
    assert np.all(paper[[4, 5]] != blended[[4, 5]])


def test_blend_weight_is_a_c1_smoothstep_from_u_low_to_u_high():
    assert blend_weight(0.0, BLEND) == 0.0 and blend_weight(BLEND.U_low, BLEND) == 0.0
    assert blend_weight(BLEND.U_high, BLEND) == 1.0 and blend_weight(20.0, BLEND) == 1.0
    assert blend_weight(0.5 * (BLEND.U_low + BLEND.U_high), BLEND) == pytest.approx(0.5)
    # 3 s^2 - 2 s^3 at s = 1/4: 3/16 - 2/64 = 5/32.
    U = BLEND.U_low + 0.25 * (BLEND.U_high - BLEND.U_low)
    assert blend_weight(U, BLEND) == pytest.approx(5.0 / 32.0)
    # Slopes vanish at both ends (C1): central differences of 1e-4 m/s.
    h = 1e-4
    for U in (BLEND.U_low, BLEND.U_high):
        slope = (blend_weight(U + h, BLEND) - blend_weight(U - h, BLEND)) / (2 * h)
        assert abs(slope) < 1e-3


@pytest.mark.parametrize("U", [0.0, 1e-9, 0.5, BLEND.U_low, 2.0])
def test_blended_model_and_its_derivatives_are_finite_down_to_standstill(U):
    f = _symbolic(BLEND)
    xi = np.array([0.0, 0.0, 0.3, U, 0.2, -0.1, 0.4, 0.5])
    for out in f(xi, [0.05, 0.3], np.ones(N_STATE)):
        assert np.all(np.isfinite(np.array(out)))


def test_the_papers_model_alone_has_no_derivative_at_standstill():
    """Why the guard: atan((V + L_f r)/U) at U = 0 (here V + L_f r = 0 as well)."""
    f = _symbolic(None)
    _, jac, _ = f(np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.0]), [0, 0], np.ones(N_STATE))
    assert not np.all(np.isfinite(np.array(jac)))


def test_below_u_low_a_steady_turn_is_the_kinematic_bicycles():
    """At 0.5 m/s with delta_f = 20 deg held, the heading turns at U tan(delta_f)/L and the
    rear axle runs on a circle of radius L/tan(delta_f) (9.07 m), the front axle on one of
    L/sin(delta_f) (9.65 m), round the same centre."""
    U, delta = 0.5, math.radians(20.0)
    L = P.wheelbase
    xi0 = np.array([0.0, 0.0, 0.0, U, 0.0, 0.0, delta, 0.0])  # V, r start off the bicycle's
    f = casadi_function(P, BLEND)
    sol = solve_ivp(
        lambda _t, s: np.array(f(s, [0.0, 0.0])[0]).ravel(),
        (0.0, 60.0),
        xi0,
        rtol=1e-10,
        atol=1e-10,
        dense_output=True,
    )
    t = np.linspace(5.0, 60.0, 200)  # 20 tau after the start: on the bicycle's values
    x, y, psi, _, V, r = sol.sol(t)[:6]
    r_k = U * math.tan(delta) / L
    np.testing.assert_allclose(r, r_k, rtol=1e-8)
    np.testing.assert_allclose(V, P.L_r * r_k, rtol=1e-8)
    rear = np.vstack((x - L * np.cos(psi), y - L * np.sin(psi)))
    # The relaxation from V = r = 0 shifts the circle by about U tau: the radii, not the
    # centre, are what the bicycle fixes. Fit the centre from the rear axle's points.
    fitted = _circle_centre(rear)
    rear_radius = np.hypot(*(rear - fitted[:, None]))
    front_radius = np.hypot(x - fitted[0], y - fitted[1])
    np.testing.assert_allclose(rear_radius, L / math.tan(delta), rtol=1e-6)
    np.testing.assert_allclose(front_radius, L / math.sin(delta), rtol=1e-6)


def _circle_centre(points: np.ndarray) -> np.ndarray:
    """Least-squares centre of points on a circle: x^2 + y^2 = 2 a x + 2 b y + c."""
    x, y = points
    A = np.column_stack((2 * x, 2 * y, np.ones_like(x)))
    (a, b, _), *_ = np.linalg.lstsq(A, x**2 + y**2, rcond=None)
    return np.array([a, b])


def test_v_and_r_on_the_bicycles_values_stay_there_while_speed_and_steering_change():
    """Kinematic rows are the rates of V_k, r_k along the motion: no lag behind them."""
    U, delta = 0.6, 0.1
    r_k = U * math.tan(delta) / P.wheelbase
    xi0 = np.array([0.0, 0.0, 0.0, U, P.L_r * r_k, r_k, delta, 0.3])
    s_f, J_x = 0.05, -0.2  # steering winds on, the acceleration falls: U stays below U_low
    f = casadi_function(P, BLEND)
    sol = solve_ivp(
        lambda _t, s: np.array(f(s, [s_f, J_x])[0]).ravel(), (0.0, 2.0), xi0, rtol=1e-11,
        atol=1e-12,
    )  # fmt: skip
    _, _, _, U_t, V_t, r_t, d_t, _ = sol.y
    assert U_t.max() < BLEND.U_low
    r_kin = U_t * np.tan(d_t) / P.wheelbase
    np.testing.assert_allclose(r_t, r_kin, atol=1e-9)
    np.testing.assert_allclose(V_t, P.L_r * r_kin, atol=1e-9)


def test_low_speed_model_names():
    assert low_speed_blend("kinematic") == LowSpeedBlend()
    assert low_speed_blend("none") is None
    with pytest.raises(ValueError, match="low_speed_model"):
        low_speed_blend("dynamic")
    with pytest.raises(ValueError, match="U_low < U_high"):
        LowSpeedBlend(U_low=3.0, U_high=1.0)
