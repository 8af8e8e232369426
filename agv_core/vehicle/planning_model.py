"""The 3-DoF planning model of the MPC, paper Eq. (14), as CasADi expressions.

State xi = [x, y, psi, U, V, r, delta_f, a_x], control zeta = [s_f, J_x]. (x, y) is the front
axle centre in world coordinates, U and V the longitudinal and lateral speeds in the body frame,
r the yaw rate. Lateral axle forces come from the pure-slip Pacejka tire at the axle loads with
longitudinal load transfer (Eq. 15-19); the lateral transfer (Eq. 20-21) only enters the tire
loads reported for the lift-off constraint (Eq. 23).
"""

from __future__ import annotations

from typing import Any, NamedTuple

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


class AxleForces(NamedTuple):
    alpha_f: Any
    alpha_r: Any
    F_yf: Any
    F_yr: Any


def slip_angles(U: Any, V: Any, r: Any, delta_f: Any, p: VehicleParams) -> tuple[Any, Any]:
    """alpha_f = atan((V + L_f r)/U) - delta_f, alpha_r = atan((V - L_r r)/U)."""
    m = ops(U, V, r, delta_f)
    return m.atan((V + p.L_f * r) / U) - delta_f, m.atan((V - p.L_r * r) / U)


def axle_forces(xi: Any, p: VehicleParams) -> AxleForces:
    """Slip angles and lateral axle forces at state xi (Pacejka at the axle loads)."""
    _, _, _, U, V, r, delta_f, a_x = (xi[i] for i in range(N_STATE))
    alpha_f, alpha_r = slip_angles(U, V, r, delta_f, p)
    F_zf, F_zr = axle_loads(a_x, V, r, p)
    return AxleForces(
        alpha_f, alpha_r, lateral_force(alpha_f, F_zf, p.tire), lateral_force(alpha_r, F_zr, p.tire)
    )


def rhs(xi: Any, zeta: Any, p: VehicleParams) -> Any:
    """xi' = A(xi) + B zeta, paper Eq. (14): a CasADi column for symbols, a numpy array else."""
    m = ops(xi, zeta)
    psi, U, V, r, a_x = xi[2], xi[3], xi[4], xi[5], xi[7]
    f = axle_forces(xi, p)
    terms = [
        U * m.cos(psi) - (V + p.L_f * r) * m.sin(psi),
        U * m.sin(psi) + (V + p.L_f * r) * m.cos(psi),
        r,
        a_x,
        (f.F_yf + f.F_yr) / p.M - U * r,
        (p.L_f * f.F_yf - p.L_r * f.F_yr) / p.I_zz,
        zeta[0],
        zeta[1],
    ]
    return ca.vertcat(*terms) if m is casadi_ops() else np.array(terms)


def loads(xi: Any, p: VehicleParams) -> TireLoads:
    """The four tire loads at state xi, paper Eq. (15)-(21), with U' = a_x and V' from Eq. (14)."""
    _, _, _, U, V, r, _, a_x = (xi[i] for i in range(N_STATE))
    f = axle_forces(xi, p)
    V_dot = (f.F_yf + f.F_yr) / p.M - U * r
    return tire_loads(a_x, V, r, V_dot, U, p)


def casadi_function(p: VehicleParams) -> ca.Function:
    """``f(xi, zeta) -> (xi_dot, loads)``: the model for numeric use (loads as a 4-vector)."""
    xi = ca.SX.sym("xi", N_STATE)
    zeta = ca.SX.sym("zeta", N_CONTROL)
    return ca.Function(
        "planning_model",
        [xi, zeta],
        [rhs(xi, zeta, p), ca.vertcat(*loads(xi, p))],
        ["xi", "zeta"],
        ["xi_dot", "F_z"],
    )
