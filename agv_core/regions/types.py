"""Values handed from the LIDAR data processor to the planner (paper section 2, Figs. 3-4)."""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

__all__ = ["RegionSequence", "SafeRegion", "SubRegion", "readonly", "row_views"]

Kind = Literal["triangle", "opening"]


def readonly(a: np.ndarray, dtype: type = float) -> np.ndarray:
    """A read-only copy of ``a``."""
    out = np.array(a, dtype=dtype, copy=True)
    out.flags.writeable = False
    return out


def row_views(a: np.ndarray, sizes: Sequence[int]) -> list[np.ndarray]:
    """``a`` cut into consecutive views of ``sizes`` rows (``np.split`` by sizes, without its
    per-call overhead, which counted where many small parts are cut per scan)."""
    stops = list(itertools.accumulate(sizes))
    return [a[stop - size : stop] for size, stop in zip(sizes, stops, strict=True)]


@dataclass(frozen=True)
class SubRegion:
    """A convex sub-region A x + B y <= C (unit normals, world coordinates), paper Eq. (22).

    ``kind`` is "opening" for a region that reaches the range (its far side is a range chord)
    and "triangle" for one closed by an obstacle boundary (pushed back by the margin).
    ``vertices`` is the counter-clockwise polygon the inequalities describe. ``feasible`` is
    False for an opening the truck cannot steer into at the current speed; triangles are always
    True.
    """

    index: int
    kind: Kind
    vertices: np.ndarray
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    neighbours: tuple[int, ...]
    feasible: bool = True

    @property
    def n_lines(self) -> int:
        return len(self.C)

    @property
    def area(self) -> float:
        x, y = self.vertices[:, 0], self.vertices[:, 1]
        return float(0.5 * (x @ np.roll(y, -1) - y @ np.roll(x, -1)))

    @property
    def centroid(self) -> np.ndarray:
        return self.vertices.mean(axis=0)

    def contains(self, points: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """Which of the (n, 2) ``points`` satisfy all the inequalities (within ``tol``)."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        return np.all(np.outer(p[:, 0], self.A) + np.outer(p[:, 1], self.B) <= self.C + tol, axis=1)


@dataclass(frozen=True)
class RegionSequence:
    """Indices of adjacent sub-regions from the first one to a feasible opening.

    ``score`` is the cosine of the angle between the opening's direction (the bisector of its
    angular span seen from the sensor) and the goal direction seen from the sensor (or the
    heading when there is no goal): 1 points straight at the goal.
    """

    indices: tuple[int, ...]
    score: float

    @property
    def opening(self) -> int:
        return self.indices[-1]

    def __len__(self) -> int:
        return len(self.indices)


@dataclass(frozen=True)
class SafeRegion:
    """Output of the LIDAR data processor: sub-regions, the first one, lines and sequences.

    ``lines`` are the simplified obstacle boundaries (one polyline per run of continuous
    returns), ``margin_lines`` the boundary rings of the safe area in view (lines and shadow
    edges pushed back by the margin, range chords), all in world coordinates. ``first`` is None
    if nothing is safe.
    """

    sub_regions: tuple[SubRegion, ...]
    first: int | None
    lines: tuple[np.ndarray, ...]
    margin_lines: tuple[np.ndarray, ...]
    sequences: tuple[RegionSequence, ...]
    margin: float
    turning_radius: float
    sensor: tuple[float, float, float]

    @property
    def openings(self) -> tuple[int, ...]:
        return tuple(s.index for s in self.sub_regions if s.kind == "opening")

    @property
    def feasible_openings(self) -> tuple[int, ...]:
        return tuple(s.index for s in self.sub_regions if s.kind == "opening" and s.feasible)

    @property
    def adjacency(self) -> dict[int, tuple[int, ...]]:
        return {s.index: s.neighbours for s in self.sub_regions}
