"""An independent (shapely) visibility model for the region tests, and sensor-frame helpers;
the random fields are ``agv_core.sim.clutter``."""

from __future__ import annotations

import numpy as np
import shapely
import shapely.affinity
from shapely.geometry import LineString, Point, Polygon

from agv_core.sensing import polygon


def _dense_outline(
    pose: tuple[float, float, float],
    obstacles: list[Polygon],
    r_max: float,
    fov: float,
    n_rays: int,
) -> tuple[np.ndarray, np.ndarray, bool]:
    """Points where dense shapely rays end (first obstacle or the range), their depths, and
    whether the field of view is the full circle (then the last ray is not repeated)."""
    x, y, h = pose
    full = fov >= 2 * np.pi - 1e-9
    a = h + np.linspace(-fov / 2, fov / 2, n_rays)
    if full:
        a = a[:-1]
    ends = np.column_stack([x + r_max * np.cos(a), y + r_max * np.sin(a)])
    rays = shapely.linestrings(np.stack([np.broadcast_to([x, y], ends.shape), ends], axis=1))
    depth = np.full(len(a), r_max)
    if obstacles:
        hits = shapely.intersection(rays, shapely.union_all(obstacles))
        has = ~shapely.is_empty(hits)
        depth[has] = shapely.distance(Point(x, y), hits[has])
    return np.column_stack([x + depth * np.cos(a), y + depth * np.sin(a)]), depth, full


def _outline_polygon(pose: tuple[float, float, float], pts: np.ndarray, full: bool) -> Polygon:
    ring = pts if full else np.vstack([pose[:2], pts])
    return shapely.make_valid(Polygon(ring)).buffer(0)


def visible_area(
    pose: tuple[float, float, float],
    obstacles: list[Polygon],
    r_max: float,
    fov: float,
    n_rays: int = 3601,
) -> Polygon:
    """Area seen from the sensor within range and field of view, by dense shapely ray casting."""
    pts, _, full = _dense_outline(pose, obstacles, r_max, fov, n_rays)
    return _outline_polygon(pose, pts, full)


def knowable_area(
    pose: tuple[float, float, float],
    obstacles: list[Polygon],
    r_max: float,
    fov: float,
    margin: float,
    n_rays: int = 3601,
) -> Polygon:
    """The part of the visible area that a scan can show to be at least ``margin`` from every
    obstacle it saw: the visible area less a band of that width along its boundary, except
    along the range and the sides of the field of view.

    That boundary is the seen obstacle surfaces and the shadow edges, the rays that graze an
    obstacle's silhouette. The hidden part of a seen obstacle may run right along a shadow edge
    without changing the scan, so no processor can keep the margin from every seen obstacle and
    reach into that band.
    """
    pts, depth, full = _dense_outline(pose, obstacles, r_max, fov, n_rays)
    visible = _outline_polygon(pose, pts, full)
    hit = depth < r_max - 1e-6
    bounding = hit | np.roll(hit, -1)  # segment i -> i + 1 ends on an obstacle or a shadow edge
    if not full:
        bounding[-1] = False  # no segment from the last ray back to the first
    idx = np.flatnonzero(bounding)
    if len(idx) == 0:
        return visible
    gaps = np.flatnonzero(np.diff(idx) > 1)
    starts, stops = np.r_[idx[0], idx[gaps + 1]], np.r_[idx[gaps], idx[-1]]
    runs = [pts[np.arange(i, j + 2) % len(pts)] for i, j in zip(starts, stops, strict=True)]
    lines = shapely.multilinestrings([shapely.linestrings(run) for run in runs])
    band = shapely.buffer(lines, margin, quad_segs=8)
    return visible.difference(band)


def crosses_obstacle(
    sensor: tuple[float, float], point: np.ndarray, obstacles: list[Polygon]
) -> bool:
    seg = LineString([sensor, tuple(point)])
    return any(seg.crosses(o) or seg.within(o) for o in obstacles)


def arc_wall(r_in: float, r_out: float, a0_deg: float, a1_deg: float, n: int = 48) -> Polygon:
    """An annular sector around the origin (sensor frame), from angle a0 to a1 (deg)."""
    a = np.deg2rad(np.linspace(a0_deg, a1_deg, n))
    outer = r_out * np.column_stack([np.cos(a), np.sin(a)])
    inner = r_in * np.column_stack([np.cos(a[::-1]), np.sin(a[::-1])])
    return polygon(np.vstack([outer, inner]))


def to_world(polys: list[Polygon], pose: tuple[float, float, float]) -> list[Polygon]:
    """Move polygons given in the sensor frame (x ahead, y left) to the world at ``pose``."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return [shapely.affinity.affine_transform(p, [c, -s, s, c, pose[0], pose[1]]) for p in polys]


def local_angle(point: np.ndarray, pose: tuple[float, float, float]) -> float:
    """Angle (deg) of a world point seen from the pose, relative to its heading."""
    d = np.asarray(point) - np.asarray(pose[:2])
    return float(np.degrees(np.mod(np.arctan2(d[1], d[0]) - pose[2] + np.pi, 2 * np.pi) - np.pi))
