"""Pacejka magic-formula tires, written once for numpy and CasADi.

Zero-slip convention (used by the planning model and the plant alike): the horizontal and
vertical shifts S_H and S_V of the magic formula are dropped, so F_y(alpha = 0) = 0 exactly and a
straight run stays straight. With them the curve would give about -270 N at zero slip
(docs/vehicle.md, "Where the model departs from the authors' code"). The sign convention makes
F_y oppose alpha (cornering stiffness PKY1 < 0).
"""

from __future__ import annotations

from typing import Any

from agv_core.vehicle.backend import ops
from agv_core.vehicle.params import PacejkaLateral


def lateral_force(alpha: Any, F_z: Any, p: PacejkaLateral) -> Any:
    """Pure-slip lateral force [N] at slip angle ``alpha`` [rad] and vertical load ``F_z`` [N].

    Magic formula (paper Fig. 6; coefficients in docs/vehicle.md, "Parameters") with S_H = S_V = 0.
    """
    m = ops(alpha, F_z)
    dfz = (F_z - p.FZ0) / p.FZ0
    C = p.PCY1
    D = (p.PDY1 + p.PDY2 * dfz) * F_z
    K = cornering_stiffness(F_z, p)
    B = K / (C * D + 1e-9)
    E = (p.PEY1 + p.PEY2 * dfz) * (1.0 - p.PEY3 * m.sign(alpha))
    Bx = B * alpha
    return D * m.sin(C * m.atan(Bx - E * (Bx - m.atan(Bx))))


def cornering_stiffness(F_z: Any, p: PacejkaLateral) -> Any:
    """dF_y/dalpha at zero slip [N/rad]: K = PKY1 FZ0 sin(2 atan(F_z / (PKY2 FZ0)))."""
    m = ops(F_z)
    return p.PKY1 * p.FZ0 * m.sin(2.0 * m.atan(F_z / (p.PKY2 * p.FZ0)))


def peak_force_ratio(F_z: Any, p: PacejkaLateral) -> Any:
    """D / F_z: the lateral friction coefficient at load F_z."""
    return p.PDY1 + p.PDY2 * (F_z - p.FZ0) / p.FZ0
