"""The 14-DoF plant truck as CasADi expressions (docs/vehicle.md, "The 14-DoF plant").

Degrees of freedom: the sprung mass's x, y, z, roll, pitch and yaw; the vertical travel of the
four unsprung masses; the spin of the four wheels. Added states: engine speed (flywheel), brake
pressure (single-state hydraulic brake) and the road-wheel steering angle (rate-limited
actuator). Horizontal motion uses the yaw frame (u, v forward and left, r yaw rate); roll and
pitch are about axes at the ground, so tire forces enter the sprung mass only through the
inertial and suspension moments. Tire loads come from tire deflection and are exactly zero when
a wheel leaves the ground.

Wheel order everywhere: front-left, front-right, rear-left, rear-right.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from agv_core.plant.combined_tire import combined_forces
from agv_core.plant.params import PlantParams
from agv_core.plant.piecewise import piecewise_linear

STATE_NAMES = (
    "X", "Y", "psi", "u", "v", "r",
    "z_s", "phi", "theta", "w_s", "p", "q",
    "z_u_fl", "z_u_fr", "z_u_rl", "z_u_rr",
    "w_u_fl", "w_u_fr", "w_u_rl", "w_u_rr",
    "omega_fl", "omega_fr", "omega_rl", "omega_rr",
    "omega_e", "brake", "delta",
)  # fmt: skip
INPUT_NAMES = ("delta_cmd", "throttle", "brake_cmd")
OUTPUT_NAMES = (
    "F_z_fl", "F_z_fr", "F_z_rl", "F_z_rr", "a_x", "a_y",
    "kappa_fl", "kappa_fr", "kappa_rl", "kappa_rr", "engine_torque", "turbine_speed",
)  # fmt: skip
N_STATE = len(STATE_NAMES)
IDX = {name: i for i, name in enumerate(STATE_NAMES)}
OUT = {name: i for i, name in enumerate(OUTPUT_NAMES)}
RPM = 2.0 * np.pi / 60.0


@dataclass(frozen=True)
class Geometry:
    """Corner positions and static loads derived from the parameters."""

    x: np.ndarray  # contact points ahead of the CG [m]
    y: np.ndarray  # contact points left of the CG [m]
    x_s: np.ndarray  # suspension points ahead of the sprung CG [m]
    F_z0: np.ndarray  # static tire loads [N]
    F_s0: np.ndarray  # static spring forces [N]
    m_s: float


def geometry(p: PlantParams) -> Geometry:
    v, s = p.vehicle, p.suspension
    half = v.track / 2.0
    x = np.array([v.L_f, v.L_f, -v.L_r, -v.L_r])
    y = np.array([half, -half, half, -half])
    F_zf0, F_zr0 = v.balanced_axle_loads()
    F_z0 = np.array([F_zf0, F_zf0, F_zr0, F_zr0]) / 2.0
    F_s0 = F_z0 - s.m_u * v.g
    x_cg_sprung = float(np.dot(F_s0, x) / F_s0.sum())
    return Geometry(x, y, x - x_cg_sprung, F_z0, F_s0, v.M - 4.0 * s.m_u)


def _tire_loads(z_u: list, w_u: list, p: PlantParams, g: Geometry) -> list:
    """Vertical tire forces from deflection; zero once the tire has left the ground."""
    s = p.suspension
    loads = []
    for i in range(4):
        deflection = g.F_z0[i] / s.k_t - z_u[i]
        force = ca.fmax(0.0, s.k_t * deflection - s.c_t * w_u[i])
        loads.append(ca.if_else(deflection > 0, force, 0.0))
    return loads


def _powertrain(omega_e: Any, omega: list, throttle: Any, n_total: Any, p: PlantParams):
    """Engine torque, torque-converter impeller torque and the drive torque of each wheel."""
    pt = p.powertrain
    full = piecewise_linear(omega_e / RPM, pt.engine_rpm, pt.engine_torque)
    drag = pt.engine_drag[0] + pt.engine_drag[1] * omega_e
    idle = pt.idle_gain * ca.fmax(0.0, pt.idle_rpm * RPM - omega_e)
    T_engine = throttle * full - (1.0 - throttle) * drag + idle
    omega_t = n_total * (omega[0] + omega[1] + omega[2] + omega[3]) / 4.0
    omega_e_safe = ca.fmax(omega_e, 1.0)
    SR = omega_t / omega_e_safe
    K_drive = piecewise_linear(SR, pt.tc_speed_ratio, pt.tc_capacity)
    TR = piecewise_linear(SR, pt.tc_speed_ratio, pt.tc_torque_ratio)
    T_pump_drive = (omega_e_safe / K_drive) ** 2
    # Overrun (turbine faster than engine): the converter couples back with unit torque ratio.
    K_over = piecewise_linear(
        omega_e_safe / ca.fmax(omega_t, 1.0), pt.tc_speed_ratio, pt.tc_capacity
    )
    T_pump_over = -((omega_t / K_over) ** 2)
    T_pump = ca.if_else(SR <= 1.0, T_pump_drive, T_pump_over)
    T_turbine = ca.if_else(SR <= 1.0, TR * T_pump_drive, T_pump_over)
    T_wheel = T_turbine * n_total * pt.efficiency / 4.0
    return T_engine, T_pump, T_wheel, omega_t


def _body_stop(angle: Any, rate: Any, p: PlantParams) -> Any:
    """Moment of the body meeting the ground once it has rolled or pitched past the stop angle.

    The model is not valid there (the truck has overturned); the stop only keeps the state
    bounded so that a run past the rollover limit ends in a report, not in a tumbling state.
    """
    s = p.suspension
    excess = ca.fmax(0.0, ca.fabs(angle) - s.body_stop)
    return ca.if_else(
        excess > 0, -s.k_body_stop * excess * ca.sign(angle) - s.c_body_stop * rate, 0.0
    )


def rhs_and_outputs(xs: Any, us: Any, n_total: Any, p: PlantParams) -> tuple[Any, Any]:
    """State derivative and outputs (tire loads, accelerations, slips, engine torque)."""
    v, s, t, a = p.vehicle, p.suspension, p.tire, p.actuators
    g = geometry(p)
    X = {name: xs[i] for name, i in IDX.items()}
    psi, u, vy, r = X["psi"], X["u"], X["v"], X["r"]
    phi, theta, w_s, p_r, q_r = X["phi"], X["theta"], X["w_s"], X["p"], X["q"]
    corners = ("fl", "fr", "rl", "rr")
    z_u = [X[f"z_u_{c}"] for c in corners]
    w_u = [X[f"w_u_{c}"] for c in corners]
    omega = [X[f"omega_{c}"] for c in corners]
    delta, brake, omega_e = X["delta"], X["brake"], X["omega_e"]
    delta_cmd, throttle, brake_cmd = us[0], us[1], us[2]

    F_z = _tire_loads(z_u, w_u, p, g)
    T_engine, T_pump, T_drive, omega_t = _powertrain(omega_e, omega, throttle, n_total, p)
    brake_max = [a.brake_torque_max_front] * 2 + [a.brake_torque_max_rear] * 2

    F_x_sum, F_y_sum, M_z = 0.0, 0.0, 0.0
    omega_dot, kappas = [], []
    for i in range(4):
        steer = delta if i < 2 else 0.0
        u_i = u - r * g.y[i]
        v_i = vy + r * g.x[i]
        u_w = u_i * ca.cos(steer) + v_i * ca.sin(steer)
        v_w = -u_i * ca.sin(steer) + v_i * ca.cos(steer)
        alpha = ca.atan(v_w / ca.fmax(ca.fabs(u_w), t.u_eps))
        kappa = (t.radius * omega[i] - u_w) / ca.fmax(ca.fabs(u_w), t.u_eps)
        F_xw, F_yw = combined_forces(kappa, alpha, F_z[i], t, v.tire.scaled(0.5))
        F_x = F_xw * ca.cos(steer) - F_yw * ca.sin(steer)
        F_y = F_xw * ca.sin(steer) + F_yw * ca.cos(steer)
        F_x_sum, F_y_sum = F_x_sum + F_x, F_y_sum + F_y
        M_z = M_z + g.x[i] * F_y - g.y[i] * F_x
        spin = ca.tanh(omega[i] / 0.5)
        T_resist = brake * brake_max[i] * spin + t.rolling_resistance * F_z[i] * t.radius * spin
        omega_dot.append((T_drive - T_resist - t.radius * F_xw) / t.I_wheel)
        kappas.append(kappa)

    F_aero = 0.5 * p.powertrain.rho_CdA * u * ca.fabs(u)
    a_x = (F_x_sum - F_aero) / v.M
    a_y = F_y_sum / v.M

    z_corner = [X["z_s"] - g.x_s[i] * ca.sin(theta) + g.y[i] * ca.sin(phi) for i in range(4)]
    w_corner = [w_s - g.x_s[i] * ca.cos(theta) * q_r + g.y[i] * ca.cos(phi) * p_r for i in range(4)]
    k = [s.k_f, s.k_f, s.k_r, s.k_r]
    c = [s.c_f, s.c_f, s.c_r, s.c_r]
    F_s = [
        g.F_s0[i] + k[i] * (z_u[i] - z_corner[i]) + c[i] * (w_u[i] - w_corner[i]) for i in range(4)
    ]

    m_s, h = g.m_s, s.h_s
    heave = (sum(F_s) - m_s * v.g) / m_s
    roll = (
        m_s * h * a_y
        + m_s * v.g * h * ca.sin(phi)
        + sum(g.y[i] * F_s[i] for i in range(4))
        + _body_stop(phi, p_r, p)
    ) / (s.I_xx + m_s * h * h)
    pitch = (
        -h * (m_s * a_x + F_aero)
        + m_s * v.g * h * ca.sin(theta)
        + _body_stop(theta, q_r, p)
        - sum(g.x_s[i] * F_s[i] for i in range(4))
    ) / (s.I_yy + m_s * h * h)
    wheel_hop = [(F_z[i] - F_s[i] - s.m_u * v.g) / s.m_u for i in range(4)]

    delta_target = ca.fmin(ca.fmax(delta_cmd, -a.steer_max), a.steer_max)
    delta_rate = ca.fmin(
        ca.fmax((delta_target - delta) / a.tau_steer, -a.steer_rate_max), a.steer_rate_max
    )

    derivative = ca.vertcat(
        u * ca.cos(psi) - vy * ca.sin(psi),
        u * ca.sin(psi) + vy * ca.cos(psi),
        r,
        a_x + vy * r,
        a_y - u * r,
        M_z / v.I_zz,
        w_s, p_r, q_r, heave, roll, pitch,
        *w_u, *wheel_hop, *omega_dot,
        (T_engine - T_pump) / p.powertrain.J_engine,
        (brake_cmd - brake) / a.tau_brake,
        delta_rate,
    )  # fmt: skip
    outputs = ca.vertcat(*F_z, a_x, a_y, *kappas, T_engine, omega_t)
    return derivative, outputs


def _rk4(f: ca.Function, state: ca.SX, us: ca.SX, n_total: ca.SX, h: float) -> ca.SX:
    """One classical Runge-Kutta step of ``h`` with the inputs held."""
    k1 = f(state, us, n_total)
    k2 = f(state + h / 2 * k1, us, n_total)
    k3 = f(state + h / 2 * k2, us, n_total)
    k4 = f(state + h * k3, us, n_total)
    return state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def _symbolic_model(p: PlantParams) -> tuple[Any, Any, Any, Any, ca.Function, ca.Function]:
    """(x, u, n_total symbols, the outputs at them, f(x, u, n_total) -> dx/dt, loads(x) -> the
    four tire loads): what both forms of the step are built from."""
    xs = ca.SX.sym("x", N_STATE)
    us = ca.SX.sym("u", len(INPUT_NAMES))
    n_total = ca.SX.sym("n_total")
    derivative, outputs = rhs_and_outputs(xs, us, n_total, p)
    f = ca.Function("f", [xs, us, n_total], [derivative])
    loads = ca.Function("loads", [xs], [outputs[:4]])
    return xs, us, n_total, outputs, f, loads


def step_function(p: PlantParams) -> ca.Function:
    """``step(x, u, n_total) -> (x_next, F_z_min, outputs)``: ``p.substeps`` RK4 steps of ``p.dt``.

    ``F_z_min`` is each tire's smallest load over the substeps (lift-off detection); inputs are
    held over the call.
    """
    xs, us, n_total, outputs, f, loads = _symbolic_model(p)
    h = p.dt
    state = x0 = ca.SX.sym("x0", N_STATE)
    fz_min = loads(x0)
    for _ in range(p.substeps):
        state = _rk4(f, state, us, n_total, h)
        fz_min = ca.fmin(fz_min, loads(state))
    out = ca.Function("out", [xs, us, n_total], [outputs])(state, us, n_total)
    return ca.Function(
        "plant_step",
        [x0, us, n_total],
        [state, fz_min, out],
        ["x", "u", "n_total"],
        ["x_next", "F_z_min", "outputs"],
        {"cse": True},
    )


def folded_step_function(p: PlantParams) -> ca.Function:
    """``step_function`` with one RK4 substep as its own function, called ``p.substeps`` times
    (``fold``) instead of unrolled: the same operations in the same order, so the same numbers
    bit for bit, but generated C a sixtieth the size (seconds to compile, not minutes). Slower
    interpreted (MX), so it is the form that gets compiled."""
    xs, us, n_total, outputs, f, loads = _symbolic_model(p)
    h = p.dt
    carried = ca.SX.sym("x_and_fz_min", N_STATE + 4)  # the state and the smallest loads so far
    state = _rk4(f, carried[:N_STATE], us, n_total, h)
    substep = ca.Function(
        "plant_substep",
        [carried, us, n_total],
        [ca.vertcat(state, ca.fmin(carried[N_STATE:], loads(state)))],
        {"cse": True},
    )
    x0 = ca.MX.sym("x0", N_STATE)
    u = ca.MX.sym("u", len(INPUT_NAMES))
    n = ca.MX.sym("n_total")
    n_sub = p.substeps
    end = substep.fold(n_sub)(
        ca.vertcat(x0, loads(x0)), ca.repmat(u, 1, n_sub), ca.repmat(n, 1, n_sub)
    )
    x_next = end[:N_STATE]
    out = ca.Function("out", [xs, us, n_total], [outputs])(x_next, u, n)
    return ca.Function(
        "plant_step_folded",
        [x0, u, n],
        [x_next, end[N_STATE:], out],
        ["x", "u", "n_total"],
        ["x_next", "F_z_min", "outputs"],
    )


def output_function(p: PlantParams) -> ca.Function:
    """``outputs(x, u, n_total)`` at one state, without integrating."""
    xs = ca.SX.sym("x", N_STATE)
    us = ca.SX.sym("u", len(INPUT_NAMES))
    n_total = ca.SX.sym("n_total")
    return ca.Function("plant_outputs", [xs, us, n_total], [rhs_and_outputs(xs, us, n_total, p)[1]])
