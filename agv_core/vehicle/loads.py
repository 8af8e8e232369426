"""Vertical tire loads with load transfer, paper Eq. (15)-(21), and the lift-off limit, Eq. (23).

Every function works on floats, numpy arrays and CasADi symbols alike.
"""

from __future__ import annotations

from typing import Any, NamedTuple

from agv_core.vehicle.params import VehicleParams


class TireLoads(NamedTuple):
    """Vertical loads of the four tires [N]: front-left, front-right, rear-left, rear-right."""

    F_zfl: Any
    F_zfr: Any
    F_zrl: Any
    F_zrr: Any


def longitudinal_transfer(U_dot: Any, V: Any, r: Any, p: VehicleParams) -> Any:
    """dF_zx = K_zx (U' - V r), paper Eq. (19)."""
    return p.K_zx * (U_dot - V * r)


def axle_loads(U_dot: Any, V: Any, r: Any, p: VehicleParams) -> tuple[Any, Any]:
    """Front and rear axle loads F_zf0 - dF_zx and F_zr0 + dF_zx (sums of Eq. 15-16 and 17-18)."""
    dF_zx = longitudinal_transfer(U_dot, V, r, p)
    return p.F_zf0 - dF_zx, p.F_zr0 + dF_zx


def tire_loads(U_dot: Any, V: Any, r: Any, V_dot: Any, U: Any, p: VehicleParams) -> TireLoads:
    """The four tire loads, paper Eq. (15)-(18) with the transfers of Eq. (19)-(21)."""
    F_zf, F_zr = axle_loads(U_dot, V, r, p)
    a_y = V_dot + U * r
    dF_zyf = p.K_zyf * a_y
    dF_zyr = p.K_zyr * a_y
    return TireLoads(
        F_zfl=F_zf / 2.0 - dF_zyf,
        F_zfr=F_zf / 2.0 + dF_zyf,
        F_zrl=F_zr / 2.0 - dF_zyr,
        F_zrr=F_zr / 2.0 + dF_zyr,
    )


def rear_lift_off_margins(loads: TireLoads, p: VehicleParams) -> tuple[Any, Any]:
    """Rear lift-off constraint, paper Eq. (23): both values must be >= 0.

    Eq. (23) is Eq. (17)-(18) with Eq. (19) and (21) substituted; the front tires never bind
    first for this truck (paper Fig. 10), so only the rear ones are constrained.
    """
    return loads.F_zrl - p.F_z_threshold, loads.F_zrr - p.F_z_threshold
