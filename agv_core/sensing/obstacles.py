"""Obstacles as shapely polygons (paper section 2: obstacles of unknown shape, seen only by LIDAR).

Obstacles may be convex or concave and may overlap; a circle becomes a regular polygon. The
helpers validate their input and raise ``ValueError`` naming the problem.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
import shapely
from shapely.geometry import Polygon

__all__ = ["box", "circle", "obstacle_edges", "polygon", "validate_obstacles"]


def _finite_xy(values: object, what: str) -> np.ndarray:
    """Return ``values`` as a float array of shape (n, 2), or raise ValueError."""
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what}: not a list of (x, y) numbers") from exc
    if arr.size == 0:
        raise ValueError(f"{what}: empty")
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{what}: expected shape (n, 2), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what}: contains NaN or infinite coordinates")
    return arr


def polygon(vertices: Sequence[Sequence[float]] | np.ndarray) -> Polygon:
    """Build a valid obstacle polygon from its boundary vertices (any orientation, not closed).

    Raises ValueError for an empty list, fewer than 3 distinct points, NaN/inf, zero area or a
    self-intersecting boundary.
    """
    xy = _finite_xy(vertices, "polygon vertices")
    if len(xy) > 1 and np.array_equal(xy[0], xy[-1]):
        xy = xy[:-1]
    if len(np.unique(xy, axis=0)) < 3:
        raise ValueError(f"polygon vertices: need at least 3 distinct points, got {len(xy)}")
    if np.linalg.matrix_rank(xy - xy.mean(axis=0), tol=1e-12 * max(1.0, np.abs(xy).max())) < 2:
        raise ValueError("polygon vertices: the points are collinear (zero area)")
    poly = Polygon(xy)
    if not poly.is_valid or poly.area <= 0.0:
        raise ValueError(f"polygon vertices: invalid polygon ({shapely.is_valid_reason(poly)})")
    return shapely.normalize(poly)


def circle(center: Sequence[float], radius: float, n: int = 32) -> Polygon:
    """A circular obstacle as a regular n-gon that contains the circle (edges tangent to it)."""
    c = _finite_xy([center], "circle center")[0]
    if not np.isfinite(radius) or radius <= 0.0:
        raise ValueError(f"circle radius: must be a positive number, got {radius}")
    if n < 3:
        raise ValueError(f"circle n: need at least 3 vertices, got {n}")
    r_vertex = radius / np.cos(np.pi / n)
    phi = np.arange(n) * (2.0 * np.pi / n)
    return polygon(c + r_vertex * np.column_stack([np.cos(phi), np.sin(phi)]))


def box(center: Sequence[float], length: float, width: float, angle: float = 0.0) -> Polygon:
    """A rectangle of ``length`` along direction ``angle`` (rad) and ``width`` across it."""
    c = _finite_xy([center], "box center")[0]
    if not (np.isfinite(length) and np.isfinite(width)) or length <= 0.0 or width <= 0.0:
        raise ValueError(f"box size: length and width must be positive, got {length}, {width}")
    if not np.isfinite(angle):
        raise ValueError("box angle: NaN or infinite")
    half = 0.5 * np.array([[length, width], [-length, width], [-length, -width], [length, -width]])
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    return polygon(c + half @ rot.T)


def validate_obstacles(obstacles: Iterable[Polygon]) -> tuple[Polygon, ...]:
    """Check that every obstacle is a non-empty, valid shapely polygon with finite coordinates."""
    out = []
    for i, poly in enumerate(obstacles):
        if not isinstance(poly, Polygon):
            raise ValueError(f"obstacle {i}: expected a shapely Polygon, got {type(poly).__name__}")
        if poly.is_empty:
            raise ValueError(f"obstacle {i}: empty polygon")
        if not np.all(np.isfinite(shapely.get_coordinates(poly))):
            raise ValueError(f"obstacle {i}: contains NaN or infinite coordinates")
        if poly.area <= 0.0 or not poly.is_valid:
            raise ValueError(f"obstacle {i}: invalid or zero-area polygon")
        out.append(poly)
    return tuple(out)


def obstacle_edges(obstacles: Iterable[Polygon]) -> np.ndarray:
    """All boundary edges (exteriors and holes) of the obstacles, (E, 4): x0, y0, x1, y1."""
    polys = validate_obstacles(obstacles)
    if not polys:
        return np.empty((0, 4))
    rings = shapely.get_rings(np.asarray(polys, dtype=object))
    coords, ring_index = shapely.get_coordinates(rings, return_index=True)
    same_ring = ring_index[1:] == ring_index[:-1]
    edges = np.hstack([coords[:-1], coords[1:]])[same_ring]
    return edges
