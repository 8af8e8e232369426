"""The 3-DoF planning model of the MPC, paper Eq. (14), as CasADi expressions.

State xi = [x, y, psi, U, V, r, delta_f, a_x], control zeta = [s_f, J_x]. (x, y) is the front
axle centre in world coordinates, U and V the longitudinal and lateral speeds in the body frame,
r the yaw rate. Lateral axle forces come from the pure-slip Pacejka tire at the axle loads with
longitudinal load transfer (Eq. 15-19); the lateral transfer (Eq. 20-21) only enters the tire
loads reported for the lift-off constraint (Eq. 23).

At walking speed the slip angles atan((V + L_f r)/U) are singular (U -> 0) and the lateral
dynamics stiff (time constant M U / (C_f + C_r), 17 ms at 1 m/s). With a ``LowSpeedBlend`` the
V' and r' rows follow the kinematic bicycle below ``U_low`` (no slip at either axle:
V = U L_r tan(delta_f) / L, r = U tan(delta_f) / L, ``kinematic_rates``), the paper's Eq. (14)
from ``U_high`` on, unchanged to the bit, and a C1 smoothstep of U between the two
(docs/planner.md, "Walking speed").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

import casadi as ca
import numpy as np

from agv_core.vehicle.backend import casadi_ops, ops
from agv_core.vehicle.loads import TireLoads, axle_loads, tire_loads
from agv_core.vehicle.params import VehicleParams
from agv_core.vehicle.tire import lateral_force

STATE_NAMES = ("x", "y", "psi", "U", "V", "r", "delta_f", "a_x")
CONTROL_NAMES = ("s_f", "J_x")
N_STATE = len(STATE_NAMES)
N_CONTROL = len(CONTROL_NAMES)
LowSpeedModel = Literal["kinematic", "none"]
LOW_SPEED_MODELS: tuple[LowSpeedModel, ...] = ("kinematic", "none")


@dataclass(frozen=True)
class LowSpeedBlend:
    """Where the kinematic bicycle takes over the lateral rows of Eq. (14), and how fast it
    pulls V and r onto their kinematic values.

    ``U_low``: at and below it the kinematic model alone; ``U_high``: at and above it the
    paper's model alone (docs/planner.md, "Walking speed", for the choice of 1 and 4 m/s);
    ``tau``: the time constant [s] by which V and r relax onto the kinematic values when they
    start off them (a measured start); once on them they stay there exactly.
    """

    U_low: float = 1.0
    U_high: float = 4.0
    tau: float = 0.25

    def __post_init__(self) -> None:
        if not 0.0 < self.U_low < self.U_high:
            raise ValueError(f"LowSpeedBlend: need 0 < U_low < U_high, got {self}")
        if not self.tau > 0.0:
            raise ValueError(f"LowSpeedBlend.tau must be > 0, got {self.tau}")


def low_speed_blend(model: LowSpeedModel) -> LowSpeedBlend | None:
    """The blend of ``[planner] low_speed_model``: "kinematic" the default one, "none" None."""
    if model not in LOW_SPEED_MODELS:
        raise ValueError(f"low_speed_model must be 'kinematic' or 'none', got {model!r}")
    return LowSpeedBlend() if model == "kinematic" else None


class AxleForces(NamedTuple):
    alpha_f: Any
    alpha_r: Any
    F_yf: Any
    F_yr: Any


def slip_angles(U: Any, V: Any, r: Any, delta_f: Any, p: VehicleParams) -> tuple[Any, Any]:
    """alpha_f = atan((V + L_f r)/U) - delta_f, alpha_r = atan((V - L_r r)/U)."""
    m = ops(U, V, r, delta_f)
    return m.atan((V + p.L_f * r) / U) - delta_f, m.atan((V - p.L_r * r) / U)


def axle_forces(xi: Any, p: VehicleParams, U: Any = None) -> AxleForces:
    """Slip angles and lateral axle forces at state xi (Pacejka at the axle loads), the slip
    angles at speed ``U`` (None: xi's own)."""
    _, _, _, U_xi, V, r, delta_f, a_x = (xi[i] for i in range(N_STATE))
    alpha_f, alpha_r = slip_angles(U_xi if U is None else U, V, r, delta_f, p)
    F_zf, F_zr = axle_loads(a_x, V, r, p)
    return AxleForces(
        alpha_f, alpha_r, lateral_force(alpha_f, F_zf, p.tire), lateral_force(alpha_r, F_zr, p.tire)
    )


def dynamic_rates(xi: Any, p: VehicleParams, U: Any = None) -> tuple[Any, Any]:
    """The lateral force per mass (F_yf + F_yr)/M, V' + U r of Eq. (14), and
    r' = (L_f F_yf - L_r F_yr)/I_zz, the slip angles at speed ``U`` (None: xi's own)."""
    f = axle_forces(xi, p, U)
    return (f.F_yf + f.F_yr) / p.M, (p.L_f * f.F_yf - p.L_r * f.F_yr) / p.I_zz


def kinematic_rates(xi: Any, zeta: Any, p: VehicleParams, tau: float) -> tuple[Any, Any]:
    """V' + U r and r' of the kinematic bicycle, whose axles do not slip: V - L_r r = 0 and
    (V + L_f r)/U = tan(delta_f), so r_k = U tan(delta_f)/L and V_k = L_r r_k.

    V' and r' are the rates of V_k and r_k along the motion (U' = a_x, delta_f' = s_f) plus a
    relaxation (V_k - V)/tau, (r_k - r)/tau: V and r that start on V_k, r_k stay on them.
    """
    m = ops(xi, zeta)
    U, V, r, delta_f, a_x = xi[3], xi[4], xi[5], xi[6], xi[7]
    tan_d = m.tan(delta_f)
    r_k = U * tan_d / p.wheelbase
    r_k_dot = (a_x * tan_d + U * (1.0 + tan_d * tan_d) * zeta[0]) / p.wheelbase
    V_dot = p.L_r * r_k_dot + (p.L_r * r_k - V) / tau
    return V_dot + U * r, r_k_dot + (r_k - r) / tau


def blend_weight(U: Any, blend: LowSpeedBlend) -> Any:
    """The paper model's share of the lateral rows: 0 up to U_low, 1 from U_high on, the C1
    smoothstep 3 s^2 - 2 s^3 of s = (U - U_low)/(U_high - U_low) between."""
    m = ops(U)
    s = m.fmin(m.fmax((U - blend.U_low) / (blend.U_high - blend.U_low), 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


def lateral_rates(
    xi: Any, zeta: Any, p: VehicleParams, blend: LowSpeedBlend | None = None
) -> tuple[Any, Any]:
    """V' and r': the paper's Eq. (14), or with ``blend`` its blend with the kinematic bicycle.

    What is blended is V' + U r (the lateral acceleration) and r'. The paper's terms are
    evaluated with the slip angles at max(U, U_low), where they are finite with finite
    derivatives, and weigh 0 (with a zero slope) up to U_low; from U_high on the weight is
    exactly 1 and V', r' are the paper's to the bit.
    """
    U, r = xi[3], xi[5]
    if blend is None:
        a_y, r_dot = dynamic_rates(xi, p)
        return a_y - U * r, r_dot
    m = ops(xi, zeta)
    w = blend_weight(U, blend)
    a_d, r_d = dynamic_rates(xi, p, m.fmax(U, blend.U_low))
    a_k, r_k = kinematic_rates(xi, zeta, p, blend.tau)
    return (w * a_d + (1.0 - w) * a_k) - U * r, w * r_d + (1.0 - w) * r_k


def rhs(xi: Any, zeta: Any, p: VehicleParams, blend: LowSpeedBlend | None = None) -> Any:
    """xi' = A(xi) + B zeta, paper Eq. (14) (with ``blend``: its lateral rows blended with the
    kinematic bicycle at low speed): a CasADi column for symbols, a numpy array else."""
    m = ops(xi, zeta)
    psi, U, V, r, a_x = xi[2], xi[3], xi[4], xi[5], xi[7]
    V_dot, r_dot = lateral_rates(xi, zeta, p, blend)
    terms = [
        U * m.cos(psi) - (V + p.L_f * r) * m.sin(psi),
        U * m.sin(psi) + (V + p.L_f * r) * m.cos(psi),
        r,
        a_x,
        V_dot,
        r_dot,
        zeta[0],
        zeta[1],
    ]
    return ca.vertcat(*terms) if m is casadi_ops() else np.array(terms)


def loads(xi: Any, p: VehicleParams, blend: LowSpeedBlend | None = None) -> TireLoads:
    """The four tire loads at state xi, paper Eq. (15)-(21), with U' = a_x and V' from Eq. (14)
    (with ``blend``: the blended V' of ``lateral_rates`` at s_f = 0, as the state nodes carry
    no control; below U_high that leaves out at most L_r U tan'(delta_f) s_f / L, 0.25 m/s^2)."""
    _, _, _, U, V, r, _, a_x = (xi[i] for i in range(N_STATE))
    V_dot, _ = lateral_rates(xi, (0.0, 0.0), p, blend)
    return tire_loads(a_x, V, r, V_dot, U, p)


def casadi_function(p: VehicleParams, blend: LowSpeedBlend | None = None) -> ca.Function:
    """``f(xi, zeta) -> (xi_dot, loads)``: the model for numeric use (loads as a 4-vector)."""
    xi = ca.SX.sym("xi", N_STATE)
    zeta = ca.SX.sym("zeta", N_CONTROL)
    return ca.Function(
        "planning_model",
        [xi, zeta],
        [rhs(xi, zeta, p, blend), ca.vertcat(*loads(xi, p, blend))],
        ["xi", "zeta"],
        ["xi_dot", "F_z"],
    )
