"""Sub-regions as the planner sees them: sets of half-planes A x + B y <= C (paper Eq. 22).

The planner duck-types the regions package's objects through ``HalfPlaneRegion``; ``ConvexRegion``
is a small implementation for tests and hand-made scenes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

SafeRegionTest = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""(x, y) arrays in world coordinates -> bool array: is the point in the safe region?"""


@runtime_checkable
class HalfPlaneRegion(Protocol):
    """Anything with 1-D arrays A, B, C describing A x + B y <= C in world coordinates."""

    @property
    def A(self) -> np.ndarray: ...
    @property
    def B(self) -> np.ndarray: ...
    @property
    def C(self) -> np.ndarray: ...


@dataclass(frozen=True)
class ConvexRegion:
    """A convex sub-region A x + B y <= C; ``kind`` is "triangle" or "opening" (paper Fig. 3)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    kind: str = "triangle"

    @classmethod
    def from_rows(cls, rows: Sequence[tuple[float, float, float]], kind: str = "triangle"):
        a = np.asarray(rows, dtype=float).reshape(-1, 3)
        return cls(a[:, 0].copy(), a[:, 1].copy(), a[:, 2].copy(), kind)


def rows_of(region: HalfPlaneRegion) -> np.ndarray:
    """(L, 3) rows [A, B, C] scaled to unit normals, so A x + B y - C is a signed distance.

    A row with A = B = 0 holds everywhere (C >= 0, kept as 0 <= 1) or nowhere (0 <= -1).
    Raises ValueError if A, B, C differ in length.
    """
    A, B, C = (np.ravel(np.asarray(v, dtype=float)) for v in (region.A, region.B, region.C))
    if not len(A) == len(B) == len(C):
        raise ValueError(f"A, B, C have different lengths {len(A)}, {len(B)}, {len(C)}")
    norm = np.hypot(A, B)
    flat = norm < 1e-12
    rows = np.column_stack((A, B, C))
    rows[flat, 2] = np.where(C[flat] >= 0, 1.0, -1.0)
    norm[flat] = 1.0
    return rows / norm[:, None]


def padded(rows: Sequence[np.ndarray], n_lines: int) -> np.ndarray:
    """(len(rows), n_lines, 3): each sub-region's (L, 3) rows, then padding rows 0 x + 0 y <= 1,
    always satisfied."""
    out = np.zeros((len(rows), n_lines, 3))
    out[:, :, 2] = 1.0
    for i, r in enumerate(rows):
        if len(r) > n_lines:
            raise ValueError(f"sub-region {i} has {len(r)} lines, more than {n_lines}")
        out[i, : len(r)] = r
    return out


def local_padded_rows(
    regions: Sequence[HalfPlaneRegion], origin: tuple[float, float], n_lines: int
) -> np.ndarray:
    """(n_phases, n_lines, 3) rows in the frame translated to ``origin`` (``padded``)."""
    local = []
    for region in regions:
        rows = rows_of(region)
        rows[:, 2] -= rows[:, 0] * origin[0] + rows[:, 1] * origin[1]
        local.append(rows)
    return padded(local, n_lines)


def excess(rows: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Largest signed distance [m] outside the sub-region of the unit ``rows`` (``rows_of``)
    at each of the 1-D points (<= 0 inside)."""
    return (rows[:, 0:1] * x + rows[:, 1:2] * y - rows[:, 2:3]).max(axis=0)


def violation(region: HalfPlaneRegion, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Largest signed distance outside the region [m] (<= 0 inside) at each point."""
    return excess(rows_of(region), np.atleast_1d(x), np.atleast_1d(y))


def union_test(regions: Sequence[HalfPlaneRegion], tolerance: float = 0.0) -> SafeRegionTest:
    """The safe region as the union of sub-regions: inside one of them, within ``tolerance``.

    A region whose arrays cannot be read is left out (it adds no safe area).
    """
    frozen = []
    for region in regions:
        try:
            frozen.append(rows_of(region))
        except (ValueError, TypeError):
            continue

    def inside(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        x, y = np.atleast_1d(x), np.atleast_1d(y)
        result = np.zeros(x.shape, dtype=bool)
        for rows in frozen:
            result |= excess(rows, x, y) <= tolerance
        return result

    return inside
