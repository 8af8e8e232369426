"""A corridor of rectangles along the shortest way through the safe area (a turn's sub-regions).

The paper's partition (``partition``) sweeps the safe area round the sensor, so the way round a
street corner crosses a fan of thin sectors, one phase each. For a sharp turn
(``planning.turn``), and near the target on the final approach (``planning.approach``), the
closed loop also offers this corridor, 1-4 phases:

1. the shortest path from the truck to the point of the safe area nearest the target, inside
   the safe area shrunk by CLEARANCE (so it keeps off the margin lines), through the
   visibility graph of that area's reflex vertices;
2. the path simplified (SIMPLIFY) and cut into segments of at least MIN_LENGTH;
3. round each segment the largest rectangle inside the safe area, grown side by side by
   bisection: left, right, then forward past the segment's end (into the next segment's
   rectangle, so that consecutive ones overlap). A rectangle never reaches back past its
   segment's start: the last one would otherwise cover the truck, and a plan could end in it
   without driving round the corner.

Each rectangle is a sub-region of four half-planes, closed (a plan into it ends where the truck
can stop before its far side).
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Callable, Sequence

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.polygon import orient
from shapely.ops import nearest_points

from agv_core.regions.types import SubRegion

__all__ = ["corridor", "rectangle", "reflex_vertices", "shortest_path"]

CLEARANCE = 1.0  # [m]: the path keeps this far inside the safe area
SIMPLIFY = 1.0  # [m]: tolerance of the path's simplification
MIN_LENGTH = 2.0  # [m]: the shortest segment
MAX_PHASES = 4
LATERAL_MAX = 12.0  # [m]: a rectangle's widest reach to either side of its segment
AHEAD_MAX = 20.0  # [m]: and past its segment's end
_COVER_EPS = 1e-6  # [m]: the safe area grown by this for the covers tests


def reflex_vertices(area: shapely.Geometry) -> np.ndarray:
    """The vertices of ``area`` (polygons, holes included) where its boundary turns away from
    its inside: the corners a shortest path inside it bends round. (n, 2)."""
    found = []
    for part in shapely.get_parts(area):
        if not isinstance(part, Polygon) or part.is_empty:
            continue
        part = orient(part, 1.0)  # the inside lies left of every ring
        for ring in (part.exterior, *part.interiors):
            c = np.asarray(ring.coords)[:-1]
            if len(c) < 3:
                continue
            before, after = c - np.roll(c, 1, axis=0), np.roll(c, -1, axis=0) - c
            cross = before[:, 0] * after[:, 1] - before[:, 1] * after[:, 0]
            found.append(c[cross < -1e-9])
    return np.vstack(found) if found else np.zeros((0, 2))


def shortest_path(area: shapely.Geometry, start: np.ndarray, end: np.ndarray) -> np.ndarray | None:
    """The shortest path from ``start`` to ``end`` inside ``area`` (both in it), as its
    vertices; None if ``end`` cannot be reached."""
    nodes = np.vstack([start, end, reflex_vertices(area)])
    test = area.buffer(_COVER_EPS)
    shapely.prepare(test)
    i, j = np.triu_indices(len(nodes), 1)
    visible = shapely.covers(test, shapely.linestrings(np.stack([nodes[i], nodes[j]], axis=1)))
    edges: list[list[tuple[int, float]]] = [[] for _ in nodes]
    for a, b in zip(i[visible], j[visible], strict=True):
        d = float(np.hypot(*(nodes[a] - nodes[b])))
        edges[a].append((b, d))
        edges[b].append((a, d))
    dist, came = [math.inf] * len(nodes), [-1] * len(nodes)
    dist[0], heap = 0.0, [(0.0, 0)]
    while heap:
        d, a = heapq.heappop(heap)
        if a == 1:
            break
        if d > dist[a]:
            continue
        for b, w in edges[a]:
            if d + w < dist[b]:
                dist[b], came[b] = d + w, a
                heapq.heappush(heap, (d + w, b))
    if not math.isfinite(dist[1]):
        return None
    path, k = [], 1
    while k != -1:
        path.append(nodes[k])
        k = came[k]
    return np.array(path[::-1])


def _segments(path: np.ndarray) -> np.ndarray:
    """The path simplified by SIMPLIFY, without vertices closer than MIN_LENGTH to the one
    kept before them (the end is always kept)."""
    path = np.asarray(LineString(path).simplify(SIMPLIFY).coords)
    kept = [path[0]]
    for p in path[1:-1]:
        if np.hypot(*(p - kept[-1])) >= MIN_LENGTH:
            kept.append(p)
    if np.hypot(*(path[-1] - kept[-1])) < MIN_LENGTH and len(kept) > 1:
        kept[-1] = path[-1]
    else:
        kept.append(path[-1])
    return np.array(kept)


class _Frame:
    """A segment's frame: from ``a`` along ``u`` (unit), ``n`` to its left."""

    def __init__(self, a: np.ndarray, b: np.ndarray) -> None:
        self.a = a
        self.length = float(np.hypot(*(b - a)))
        self.u = (b - a) / self.length
        self.n = np.array([-self.u[1], self.u[0]])

    def polygon(self, s0: float, s1: float, right: float, left: float) -> Polygon:
        def at(s: float, lateral: float) -> np.ndarray:
            return self.a + s * self.u + lateral * self.n

        return Polygon([at(s0, -right), at(s1, -right), at(s1, left), at(s0, left)])


def _grow(fits: Callable[[float], bool], lo: float, hi: float, steps: int = 14) -> float:
    """The largest value in [lo, hi] that ``fits`` (which holds at lo), to (hi - lo) / 2^steps."""
    if fits(hi):
        return hi
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        if fits(mid):
            lo = mid
        else:
            hi = mid
    return lo


def rectangle(
    test: shapely.Geometry, a: np.ndarray, b: np.ndarray
) -> tuple[_Frame, float, float, float, float] | None:
    """The rectangle round the segment a-b that ``test`` covers, grown left, right and ahead
    (module docstring, step 3): its frame and (s0, s1, right, left); None if not even a thin
    one round the segment fits."""
    f = _Frame(a, b)
    s0, s1, right, left = 0.0, f.length, 0.05, 0.05
    if not test.covers(f.polygon(s0, s1, right, left)):
        return None
    left = _grow(lambda w: test.covers(f.polygon(s0, s1, right, w)), left, LATERAL_MAX)
    right = _grow(lambda w: test.covers(f.polygon(s0, s1, w, left)), right, LATERAL_MAX)
    s1 = _grow(lambda s: test.covers(f.polygon(s0, s, right, left)), s1, f.length + AHEAD_MAX)
    return f, s0, s1, right, left


def corridor(
    area: shapely.Geometry,
    start: Sequence[float],
    target: Sequence[float],
    first_index: int,
) -> tuple[SubRegion, ...]:
    """The corridor's sub-regions (module docstring) from the truck at ``start`` towards
    ``target`` through the safe ``area``, indexed from ``first_index`` and neighbours in
    turn; () if there is none (no area, the target's nearest point within MIN_LENGTH, no
    path, or a segment with no room)."""
    if area.is_empty:
        return ()
    inner = area.buffer(-CLEARANCE)
    if inner.is_empty:
        return ()
    start = np.asarray(start, float)
    target = np.asarray(target, float)
    a0 = start if inner.covers(Point(*start)) else _nearest(inner, start)
    end = target if inner.covers(Point(*target)) else _nearest(inner, target)
    if np.hypot(*(end - a0)) < MIN_LENGTH:
        return ()
    path = shortest_path(inner, a0, end)
    if path is None:
        return ()
    path = _segments(path)
    test = area.buffer(_COVER_EPS)
    shapely.prepare(test)
    boxes = []
    for a, b in itertools.pairwise(path):
        box = rectangle(test, a, b)
        if box is None:
            return ()
        boxes.append(box)
        if len(boxes) >= MAX_PHASES:
            break
    last = first_index + len(boxes) - 1
    return tuple(
        _sub_region(first_index + k, box, first_index, last) for k, box in enumerate(boxes)
    )


def _nearest(area: shapely.Geometry, point: np.ndarray) -> np.ndarray:
    return np.array(nearest_points(area, Point(*point))[0].coords[0])


def _sub_region(
    index: int, box: tuple[_Frame, float, float, float, float], first: int, last: int
) -> SubRegion:
    """A rectangle as the sub-region A x + B y <= C (ahead, behind, left, right), closed."""
    f, s0, s1, right, left = box
    u, n = f.u, f.n
    A = np.array([u[0], -u[0], n[0], -n[0]])
    B = np.array([u[1], -u[1], n[1], -n[1]])
    C = np.array([u @ f.a + s1, -(u @ f.a + s0), n @ f.a + left, -(n @ f.a - right)])
    vertices = np.asarray(f.polygon(s0, s1, right, left).exterior.coords)[:-1]
    neighbours = tuple(k for k in (index - 1, index + 1) if first <= k <= last)
    return SubRegion(index, "triangle", vertices, A, B, C, neighbours)
