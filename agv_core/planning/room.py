"""Where a braking fallback may go: the step's safe region and the chains of sub-regions in it.

The safe region is the union of the step's sub-regions (paper Eq. 22, each A x + B y <= C). A
braking plan is judged point by point against it: its front axle point (paper Eq. 4) and, with
the body footprint, the centres of the body circles ahead of the start line (the LIDAR at the
front sees nothing behind it; the OCP lets those off too, ``footprint.behind_start``). The
chains are sequences of adjacent sub-regions from the first one; the fallback brakes along a
polyline through each chain's intersections (``warmstart.waypoints``, the OCP's cold guess),
so it can follow a bend of the corridor instead of braking straight into its edge.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from agv_core.planning.footprint import centres
from agv_core.planning.halfplanes import HalfPlaneRegion, excess, padded, rows_of
from agv_core.planning.plan import Trajectory
from agv_core.planning.warmstart import waypoints

REACH_SHARE = 0.9  # the polyline stays within 0.9 R_lidar of the start, as the cold guess
TOLERANCE = 1e-9  # [m]: a point this far out of a sub-region (rounding) still lies in it


def _readable_rows(region: HalfPlaneRegion) -> np.ndarray | None:
    """The region's unit rows (``halfplanes.rows_of``), None if they cannot be read or are
    not all finite (such a region adds no room, as in ``halfplanes.union_test``)."""
    try:
        rows = rows_of(region)
    except (ValueError, TypeError):
        return None
    return rows if len(rows) and np.all(np.isfinite(rows)) else None


@dataclass(frozen=True)
class BrakingRoom:
    """The unit rows [A, B, C] (``halfplanes.rows_of``) of the step's sub-regions, whose union
    is the safe region, and of the chains of adjacent sub-regions, each from the first one,
    that a braking fallback may follow."""

    regions: tuple[np.ndarray, ...]
    chains: tuple[tuple[np.ndarray, ...], ...] = ()

    @classmethod
    def of(
        cls,
        regions: Sequence[HalfPlaneRegion],
        chains: Sequence[Sequence[HalfPlaneRegion]] = (),
    ) -> BrakingRoom:
        """The room of these sub-regions and chains; a sub-region whose rows cannot be read
        is left out, and so is a chain with one."""
        rows = [_readable_rows(region) for region in regions]
        chain_rows = [[_readable_rows(region) for region in chain] for chain in chains]
        return cls(
            tuple(r for r in rows if r is not None),
            tuple(tuple(c) for c in chain_rows if c and all(r is not None for r in c)),
        )

    @classmethod
    def of_sequences(cls, sequences: Sequence[Sequence[HalfPlaneRegion]]) -> BrakingRoom:
        """The room of the planner's sequences alone: their sub-regions, each sequence a chain."""
        seen: dict[int, HalfPlaneRegion] = {}
        for seq in sequences:
            for region in seq:
                seen.setdefault(id(region), region)
        return cls.of(tuple(seen.values()), sequences)


def outside(rows: Sequence[np.ndarray], x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """How far [m] each point lies outside the union of the sub-regions given by their unit
    ``rows`` (``halfplanes.rows_of``): the smallest over the sub-regions of the largest signed
    row distance (<= 0 inside one of them); +inf with no sub-region."""
    x, y = np.ravel(x), np.ravel(y)
    out = np.full(x.shape, np.inf)
    for r in rows:
        out = np.minimum(out, excess(r, x, y))
    return out


def checked_points(trajectory: Trajectory, offsets: tuple[float, ...]) -> np.ndarray:
    """(n_points, n_samples, 2): the front axle point and the body circles' centres
    (``offsets`` ahead of it) at every sample; a centre behind the start line (through the
    first sample's point, square to its heading) is NaN, not checked."""
    front = np.stack((trajectory.x, trajectory.y), axis=-1)[None]
    if not offsets:
        return front
    c = centres(trajectory.x, trajectory.y, trajectory.psi, offsets)
    x0, y0, psi0 = trajectory.x[0], trajectory.y[0], trajectory.psi[0]
    ahead = (c[..., 0] - x0) * math.cos(psi0) + (c[..., 1] - y0) * math.sin(psi0)
    c[ahead < 0.0] = np.nan
    return np.concatenate((front, c), axis=0)


def leaving(
    trajectory: Trajectory, room: BrakingRoom, offsets: tuple[float, ...]
) -> tuple[float, float]:
    """When the trajectory first leaves the safe region [s] (+inf if it never does), and how
    far out of it it gets [m] (0 if it never leaves): a sample leaves it when one of its
    ``checked_points`` lies outside every sub-region. With no sub-region it leaves at once,
    infinitely far.

    A truck on the edge of the safe area may start outside it (the processor's sweep may start
    up to ``footprint.START_HOLD`` = 0.5 m inside it): then every plan leaves it at once and the
    fallback takes the one that gets least far out (docs/decisions.md, "The braking fallback
    follows the safe region").
    """
    if not room.regions:
        return float(trajectory.t[0]), math.inf
    points = checked_points(trajectory, offsets)
    depth = outside(room.regions, points[..., 0], points[..., 1]).reshape(points.shape[:2])
    depth = np.where(np.isnan(points[..., 0]), -np.inf, depth).max(axis=0)
    out = np.flatnonzero(depth > TOLERANCE)
    if not len(out):
        return math.inf, 0.0
    return float(trajectory.t[out[0]]), float(depth.max())


def chain_polyline(
    chain: Sequence[np.ndarray],
    start: tuple[float, float],
    heading: float,
    goal: tuple[float, float],
    R_lidar: float,
) -> np.ndarray:
    """(n, 2) world points from ``start`` through a point of each consecutive intersection of
    the chain to the point of its last sub-region nearest ``goal``, within 0.9 R_lidar
    (``warmstart.waypoints``, the OCP's cold guess); at least the start and one point ahead.
    ``chain``: each sub-region's unit rows."""
    rows = padded(chain, max(len(r) for r in chain))
    points = waypoints(
        rows, np.asarray(start, float), heading, np.asarray(goal, float), REACH_SHARE * R_lidar
    )
    if len(points) < 2:
        ahead = np.asarray(start) + REACH_SHARE * R_lidar * np.array(
            [math.cos(heading), math.sin(heading)]
        )
        points = np.vstack((points[:1], ahead))
    return points


__all__ = ["BrakingRoom", "chain_polyline", "checked_points", "leaving", "outside"]
