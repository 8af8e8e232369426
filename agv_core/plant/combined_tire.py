"""Combined-slip magic-formula tire of the plant: one tire, per-tire load.

The lateral pure-slip curve is the planning model's axle curve scaled to one tire (nominal load
FZ0 / 2, which makes two equally loaded tires give exactly the axle force), with the same
zero-slip convention (see ``agv_core.vehicle.tire``). Longitudinal force and the combined-slip
weighting functions G_xa, G_yk follow the magic formula's usual form.
"""

from __future__ import annotations

from typing import Any

from agv_core.plant.params import CombinedSlipTire
from agv_core.vehicle.backend import ops
from agv_core.vehicle.params import PacejkaLateral
from agv_core.vehicle.tire import lateral_force


def longitudinal_force(kappa: Any, F_z: Any, t: CombinedSlipTire) -> Any:
    """Pure-slip longitudinal force [N] at slip ratio ``kappa``."""
    m = ops(kappa, F_z)
    D = t.mu_x * F_z
    B = t.k_x * F_z / (t.C_x * D + 1e-9)
    Bk = B * kappa
    return D * m.sin(t.C_x * m.atan(Bk - t.E_x * (Bk - m.atan(Bk))))


def combined_forces(
    kappa: Any, alpha: Any, F_z: Any, t: CombinedSlipTire, lateral: PacejkaLateral
) -> tuple[Any, Any]:
    """(F_x, F_y) in the wheel frame under combined slip: F_x0 G_xa and F_y0 G_yk."""
    m = ops(kappa, alpha, F_z)
    G_xa = m.cos(t.r_Cx1 * m.atan(t.r_Bx1 * m.cos(m.atan(t.r_Bx2 * kappa)) * alpha))
    G_yk = m.cos(t.r_Cy1 * m.atan(t.r_By1 * m.cos(m.atan(t.r_By2 * alpha)) * kappa))
    return longitudinal_force(kappa, F_z, t) * G_xa, lateral_force(alpha, F_z, lateral) * G_yk
