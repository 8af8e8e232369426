"""Safety margin on the simplified lines (paper section 2, Fig. 2b).

The planner treats the truck as a point, so the seen free space is eroded by the margin
(half the truck's width plus a buffer) plus the simplification tolerance. The erosion pushes back
the obstacle lines, the shadow edges behind obstacles (an unseen part of an obstacle may lie just
behind them) and the sides of the field of view beyond their first return (a seen obstacle may
continue out of view there). It spares the sides of the field of view between the sensor and
their first return, and the range chords, which the ring carries moved out by the erosion
distance. Corners are mitred, which keeps at least the margin from a corner.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon

__all__ = ["erode", "fov_wedge", "free_polygon"]


def _mirror(point: np.ndarray, angle: float) -> np.ndarray:
    """Reflection of ``point`` in the line through the sensor at ``angle``."""
    c, s = np.cos(2.0 * angle), np.sin(2.0 * angle)
    return np.array([c * point[0] + s * point[1], s * point[0] - c * point[1]])


def _cap(ring: np.ndarray, fov: float) -> np.ndarray:
    """Points behind the sensor that close the ring around the area out of view.

    Next to each side of the field of view the ring is mirrored in that side, so that the
    mitred erosion puts its corner on the side itself (no sliver next to it). Behind, the points
    lie at the smaller of the first returns on the two sides: a side of the field of view is
    interior only up to its first return; beyond it a seen obstacle may continue out of view,
    and the margin applies there too.
    """
    half = 0.5 * fov
    back = 2.0 * np.pi - fov
    left = _mirror(ring[-2], half) if len(ring) > 1 else ring[-1]
    right = _mirror(ring[1], -half) if len(ring) > 1 else ring[0]
    a_left = np.mod(np.arctan2(left[1], left[0]) - half, 2 * np.pi)
    a_right = np.mod(-half - np.arctan2(right[1], right[0]), 2 * np.pi)
    ends = []
    if 1e-9 < a_left < 0.4 * back and np.hypot(*left) > 1e-9:
        ends.append(left)
    radius = min(np.hypot(*ring[0]), np.hypot(*ring[-1]))
    k = max(3, int(np.ceil(back / 0.5)))
    a = np.linspace(half + 0.45 * back, 2.0 * np.pi - half - 0.45 * back, k)
    arc = radius * np.column_stack([np.cos(a), np.sin(a)])
    tail = [right] if 1e-9 < a_right < 0.4 * back and np.hypot(*right) > 1e-9 else []
    return np.vstack([*ends, arc, *tail])


def free_polygon(ring: np.ndarray, fov: float, cyclic: bool) -> Polygon:
    """The seen free space, extended out of view so that erosion spares the field of view's sides.

    ``ring`` is the counter-clockwise boundary from the right edge of the field of view to its
    left edge (sensor frame). For a field of view under 360 deg it is closed behind the sensor.
    """
    if len(ring) == 0:
        return Polygon()
    pts = ring if cyclic else np.vstack([ring, _cap(ring, fov)])
    poly = Polygon(pts)
    if not poly.is_valid:
        poly = shapely.make_valid(poly)
        if isinstance(poly, MultiPolygon | Polygon):
            return poly
        return shapely.union_all([g for g in shapely.get_parts(poly) if isinstance(g, Polygon)])
    return poly


def erode(
    free: Polygon | MultiPolygon, distance: float, mitre_limit: float
) -> Polygon | MultiPolygon:
    """Points of ``free`` at least ``distance`` from its boundary (mitred joins: conservative)."""
    if free.is_empty:
        return Polygon()
    safe = free.buffer(-distance, join_style="mitre", mitre_limit=mitre_limit)
    return shapely.remove_repeated_points(safe, 1e-7)


def fov_wedge(fov: float, range_max: float) -> Polygon:
    """The field of view as a polygon reaching past the range (sensor frame)."""
    n = max(2, int(np.ceil(fov / 0.25)) + 1)
    a = np.linspace(-0.5 * fov, 0.5 * fov, n)
    arc = 2.0 * range_max * np.column_stack([np.cos(a), np.sin(a)])
    if fov >= 2.0 * np.pi - 1e-9:
        return Polygon(arc[:-1])
    return Polygon(np.vstack([[0.0, 0.0], arc]))
