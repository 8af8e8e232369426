"""Which far lines of a closed sub-region the plan's end must keep a stopping distance from.

A sequence into a closed sub-region (the pocket behind a gap, ``sim.closed_loop.with_pocket``)
must end where the truck can still brake to rest before that sub-region's far side, in the spirit
of paper Eq. (11). In a corridor the pocket's far lines are mostly its sides, the band's edges
running along the truck's way: keeping the full stopping distance square to them asked a truck
in a 4.5 m corridor, its band 1 m wide, to end slower than 1 m/s, and it came to a stop.

A truck braking straight on along its heading u from the plan's end p stops at p + d u, which
stays before the line n . x = c (unit normal n, away from the sensor) exactly when
n . p <= c - d (n . u). So each far line's row gets the stopping distance weighted by
max(0, n . u): 1 for a line square ahead, 0 for one along the way or behind. The heading is the
truck's at the start of the plan.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["heading_weights"]


def heading_weights(far: np.ndarray, rows: np.ndarray, psi: float) -> np.ndarray:
    """``far`` (1 for the far lines of ``rows``, (n, 3) rows A, B, C) weighted by
    max(0, n . u), u = (cos psi, sin psi), n the rows' unit normals (padding rows stay 0)."""
    norm = np.hypot(rows[:, 0], rows[:, 1])
    along = (rows[:, 0] * math.cos(psi) + rows[:, 1] * math.sin(psi)) / np.maximum(norm, 1e-12)
    return far * np.maximum(along, 0.0)
