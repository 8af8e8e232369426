"""Meshes and segment arrays for the scene, from the planner's values (no viser here)."""

from __future__ import annotations

import math

import numpy as np
import trimesh
from shapely.geometry import Polygon

from agv_core.planning.plan import Trajectory
from agv_core.regions.types import SafeRegion
from agv_core.sensing.lidar import Scan
from app import style

OBSTACLE_HEIGHT = 4.0  # [m] tall enough to read as walls from the chase camera
GROUND_MARGIN = 300.0  # [m] the ground grid is this much wider than the start-goal span


def ground(start: tuple[float, float], goal: tuple[float, float]) -> tuple[float, float, float]:
    """Centre (x, y) and side of the square ground grid drawn under a field."""
    (sx, sy), (gx, gy) = start, goal
    side = max(abs(gx - sx), abs(gy - sy)) + GROUND_MARGIN
    return (sx + gx) / 2, (sy + gy) / 2, side


def on_ground(x: float, y: float, ground_square: tuple[float, float, float]) -> bool:
    cx, cy, side = ground_square
    return abs(x - cx) <= side / 2 and abs(y - cy) <= side / 2


def prism(polygon: Polygon, origin: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of ``polygon`` extruded upwards, relative to ``origin``."""
    mesh = trimesh.creation.extrude_polygon(polygon, OBSTACLE_HEIGHT)
    vertices = np.asarray(mesh.vertices, dtype=np.float32)
    vertices[:, 0] -= origin[0]
    vertices[:, 1] -= origin[1]
    return vertices, np.asarray(mesh.faces, dtype=np.uint32)


RAY_CHOICES = ("some", "all", "hits", "off")  # "some": every RAY_EVERY-th ray, hits marked
RAY_EVERY = 8


def shown_rays(scan: Scan, choice: str) -> np.ndarray:
    """Indices of the rays drawn for a ``RAY_CHOICES`` choice."""
    n = len(scan.points)
    if choice == "all":
        return np.arange(n)
    if choice == "hits":
        return np.flatnonzero(scan.hit)
    if choice == "some":
        return np.arange(0, n, RAY_EVERY)
    return np.arange(0)


def ray_segments(scan: Scan, choice: str = "all", z: float = 0.6) -> tuple[np.ndarray, np.ndarray]:
    """(N, 2, 3) segments of the rays ``choice`` shows, (N, 2, 3) colours: hits red, no-hits
    light blue. One degenerate segment when there are none (viser needs one)."""
    keep = shown_rays(scan, choice)
    if len(keep) == 0:
        return np.zeros((1, 2, 3), dtype=np.float32), np.zeros((1, 2, 3), dtype=np.uint8)
    end = scan.points[keep]
    n = len(end)
    points = np.zeros((n, 2, 3), dtype=np.float32)
    points[:, 0, :2] = (scan.x, scan.y)
    points[:, 1, :2] = end
    points[:, :, 2] = z
    hit = scan.hit[keep]
    colours = np.where(hit[:, None, None], style.RAY_HIT, style.RAY_MISS).astype(np.uint8)
    return points, np.broadcast_to(colours, (n, 2, 3)).copy()


def hit_points(scan: Scan, choice: str, z: float = 0.6) -> np.ndarray:
    """(N, 3) ends of the rays that hit, marked for ``choice`` "some" and "hits" (else one
    point under the ground: viser needs one)."""
    if choice not in ("some", "hits") or not scan.hit.any():
        return np.array([[scan.x, scan.y, -1.0]], dtype=np.float32)
    end = scan.points[scan.hit]
    return np.column_stack([end, np.full(len(end), z)]).astype(np.float32)


def region_meshes(
    region: SafeRegion, chosen: tuple[int, ...] | None, z: float = 0.05
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Fan-triangulated sub-regions grouped by how they are drawn.

    Groups: ``chosen`` (the chosen sequence), ``triangle``, ``opening`` (feasible) and
    ``infeasible`` (openings the truck cannot steer into).
    """
    groups: dict[str, list[np.ndarray]] = {
        "chosen": [],
        "triangle": [],
        "opening": [],
        "infeasible": [],
    }
    chosen_set = set(chosen or ())
    for sub in region.sub_regions:
        if sub.index in chosen_set:
            key = "chosen"
        elif sub.kind == "opening":
            key = "opening" if sub.feasible else "infeasible"
        else:
            key = "triangle"
        groups[key].append(np.asarray(sub.vertices, dtype=float))
    return {key: _fans(polys, z + 0.02 * (key == "chosen")) for key, polys in groups.items()}


def _fans(polygons: list[np.ndarray], z: float) -> tuple[np.ndarray, np.ndarray]:
    vertices, faces, offset = [], [], 0
    for poly in polygons:
        n = len(poly)
        if n < 3:
            continue
        vertices.append(np.column_stack([poly, np.full(n, z)]))
        faces.extend((offset, offset + k, offset + k + 1) for k in range(1, n - 1))
        offset += n
    if not vertices:
        return np.zeros((3, 3), dtype=np.float32), np.array([[0, 1, 2]], dtype=np.uint32)
    return np.vstack(vertices).astype(np.float32), np.array(faces, dtype=np.uint32)


def outline_segments(region: SafeRegion, z: float = 0.1) -> np.ndarray:
    """(N, 2, 3) edges of every sub-region (the partition's lines)."""
    segments = []
    for sub in region.sub_regions:
        v = np.asarray(sub.vertices, dtype=float)
        segments.extend(np.stack([v, np.roll(v, -1, axis=0)], axis=1))
    return polyline_array(segments, z)


def polyline_array(segments: list[np.ndarray] | np.ndarray, z: float) -> np.ndarray:
    if len(segments) == 0:
        return np.zeros((1, 2, 3), dtype=np.float32)
    seg = np.asarray(segments, dtype=float)
    out = np.zeros((len(seg), 2, 3), dtype=np.float32)
    out[:, :, :2] = seg
    out[:, :, 2] = z
    return out


def path_segments(xy: np.ndarray, z: float) -> np.ndarray:
    """(N-1, 2, 3) segments joining consecutive points of an (N, 2) path."""
    xy = np.asarray(xy, dtype=float)
    if len(xy) < 2:
        return np.zeros((1, 2, 3), dtype=np.float32)
    return polyline_array(np.stack([xy[:-1], xy[1:]], axis=1), z)


def trajectory_segments(trajectories: list[Trajectory], z: float) -> np.ndarray:
    parts = [path_segments(np.column_stack([t.x, t.y]), z) for t in trajectories if len(t.x) > 1]
    return np.concatenate(parts) if parts else np.zeros((1, 2, 3), dtype=np.float32)


def ribbon(
    trajectory: Trajectory, half_width: float, z: float, step: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """A flat band ``2 half_width`` wide along a trajectory (points about ``step`` m apart):
    vertices (2 n, 3) and triangles (2 (n - 1), 3); None-free even for a trajectory at rest."""
    xy = np.column_stack([trajectory.x, trajectory.y]).astype(float)
    keep = [0]
    for i in range(1, len(xy)):
        if np.hypot(*(xy[i] - xy[keep[-1]])) >= step or i == len(xy) - 1:
            keep.append(i)
    xy = xy[keep]
    if len(xy) < 2:  # a plan that does not move: a small square around where it stands
        xy = np.array([xy[0] - (half_width, 0.0), xy[0] + (half_width, 0.0)])
    d = np.gradient(xy, axis=0)
    d /= np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)[:, None]
    normal = np.column_stack([-d[:, 1], d[:, 0]]) * half_width
    left, right = xy + normal, xy - normal
    n = len(xy)
    vertices = np.zeros((2 * n, 3), dtype=np.float32)
    vertices[0::2, :2], vertices[1::2, :2], vertices[:, 2] = left, right, z
    k = np.arange(n - 1)
    faces = np.concatenate(
        [
            np.column_stack([2 * k, 2 * k + 1, 2 * k + 2]),
            np.column_stack([2 * k + 1, 2 * k + 3, 2 * k + 2]),
        ]
    ).astype(np.int32)
    return vertices, faces


def goal_arrow(
    x: float, y: float, phi_g: float, length: float = 15.0, z: float = 0.3
) -> np.ndarray:
    """(1, 2, 3) arrow through the goal along the approach direction phi_g."""
    d = np.array([math.cos(phi_g), math.sin(phi_g)]) * length / 2
    return np.array([[[x - d[0], y - d[1], z], [x + d[0], y + d[1], z]]], dtype=np.float32)


def velocity_arrow(
    x: float, y: float, vx: float, vy: float, z: float, seconds: float
) -> np.ndarray:
    """(3, 2, 3) arrow from (x, y) to where a velocity (vx, vy) takes it in ``seconds``: the
    shaft and two head strokes, each a quarter of the shaft (at most 3 m) at 25 deg to it.
    A zero velocity gives three zero-length segments at (x, y)."""
    dx, dy = vx * seconds, vy * seconds
    length = math.hypot(dx, dy)
    tip = np.array([x + dx, y + dy, z])
    segments = [[[x, y, z], tip]]
    head = min(0.25 * length, 3.0)
    back = math.atan2(-dy, -dx) if length > 0.0 else 0.0
    for side in (-1.0, 1.0):
        a = back + side * math.radians(25.0)
        segments.append([tip, tip + head * np.array([math.cos(a), math.sin(a), 0.0])])
    return np.array(segments, dtype=np.float32)


def speed_segment_colours(trajectory: Trajectory) -> np.ndarray:
    """(N-1, 2, 3) colours of a trajectory's segments by its planned speed U (style scale)."""
    u = np.asarray(trajectory.U, dtype=float)
    if len(u) < 2:
        return np.zeros((1, 2, 3), dtype=np.uint8)
    mid = (u[:-1] + u[1:]) / 2
    colours = np.array(style.speed_colours(mid), dtype=np.uint8)
    return np.repeat(colours[:, None, :], 2, axis=1)
