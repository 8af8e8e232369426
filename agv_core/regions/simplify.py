"""Line simplification of the scanned obstacle boundary (paper section 2, Fig. 2b).

The returns are turned into a conservative boundary of the seen free space, in the sensor frame
(x along the heading, y to the left), and then simplified with Douglas-Peucker:

1. A corner of 90 deg or blunter between two rays comes at most half a ray spacing
   (w = r sin(eps)) nearer than the nearer of their returns. Within a run (below) the surface is
   taken as straight between neighbouring returns that differ by at most k = ``steep_factor``
   ray spacings, so every return is pulled towards the sensor by (1/2 + k) w: the straight line
   between two pulled returns then stays nearer than any such corner. Between steeper
   neighbours (a grazing face, or a corner or jump the rays cannot resolve) the free depth is
   the nearer return: a "staircase" point on the farther ray.
2. A jump between neighbouring returns larger than max(jump_threshold, jump_factor r sin(eps))
   starts a new obstacle run. Across a jump (and next to a ray with no hit) the nearer
   obstacle may reach up to the next ray and its silhouette corner may come nearer than its
   return: the staircase point goes one ray spacing (r sin(eps)) nearer still, which covers
   silhouette faces up to 45 deg from square to the ray. The edge from it out to the farther
   return is a shadow edge.
   A grazing straight surface (a wall along a corridor) is the exception: its returns differ
   by many ray spacings, but three in a row lie on one line (within ``simplify_tol``). There
   neighbouring returns of the line are one surface, neither a jump nor a staircase, and each
   return is moved one more ray spacing r sin(eps) towards the sensor, square to the surface:
   a corner of 90 deg or blunter hidden between two rays, its face square to the surface,
   reaches no farther out before the farther ray would see it. Without this the staircase
   points and shadow edges, each pushed back by the margin, cut notches into a corridor's band
   at every ray, down to a few centimetres of it.
3. Each run is simplified on its own by Douglas-Peucker with tolerance ``simplify_tol``, so the
   simplified line stays within that tolerance of the returns.
4. Rays with no hit lie on the range; their arc is replaced by chords between grid angles
   k ``max_chord_deg`` from the heading (ends of a gap are kept; no chord under 0.3 of a step),
   at the range pulled in by half a ray spacing (a corner of 90 deg or blunter between two
   rays that saw nothing reaches no farther in); this keeps the free space inside the range.
   The margin is not taken from the range: the world beyond it is unknown anyway, and the plan
   is redone every 0.5 s, long before its end is reached (paper Eq. 12 only keeps the end
   point within the range).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from agv_core.regions.settings import RegionSettings
from agv_core.regions.types import row_views

__all__ = ["Boundary", "free_boundary"]


@dataclass(frozen=True)
class Boundary:
    """The simplified boundary of the seen free space, in the sensor frame.

    ``ring`` runs counter-clockwise around the sensor (from the right end of the field of view
    to its left end, or all around for a full circle). ``lines`` are the simplified obstacle runs
    (polylines, a subset of ``ring``). ``chords`` are (n, 2, 2) range chords.
    """

    ring: np.ndarray
    lines: tuple[np.ndarray, ...]
    chords: np.ndarray


def _polar(angle: np.ndarray, depth: np.ndarray) -> np.ndarray:
    return np.column_stack([depth * np.cos(angle), depth * np.sin(angle)])


def _run_labels(depth: np.ndarray, hit: np.ndarray, cyclic: bool, thr: np.ndarray) -> np.ndarray:
    """Label maximal runs of rays: no-hit runs, and hit runs without a jump inside."""
    nxt = np.roll(np.arange(len(depth)), -1)
    brk = (hit != hit[nxt]) | (hit & (np.abs(depth - depth[nxt]) > thr))
    if not cyclic:
        brk[-1] = True
    labels = np.concatenate([[0], np.cumsum(brk[:-1])])
    if cyclic and not brk[-1] and brk.any():
        labels[labels == labels[-1]] = 0
    return labels


def _remove_peeks(depth: np.ndarray, cyclic: bool) -> np.ndarray:
    """A single ray farther than both neighbours adds only a zero-width spike: cut it back."""
    if len(depth) < 3:
        return depth
    prev, nxt = np.roll(depth, 1), np.roll(depth, -1)
    peak = (depth > prev) & (depth > nxt)
    if not cyclic:
        peak[[0, -1]] = False
    return np.where(peak, np.maximum(prev, nxt), depth)


def _straight_pairs(points: np.ndarray, hit: np.ndarray, cyclic: bool, tol: float) -> np.ndarray:
    """Per ray k, whether the returns of rays k and k + 1 lie on one straight surface: one of
    them lies within ``tol`` of the line through its two neighbours (three returns in a row
    on a line, to within the simplification tolerance). ``tol`` = 0: none."""
    n = len(points)
    straight = np.zeros(n, dtype=bool)
    if tol <= 0.0 or n < 3:
        return straight
    prev, nxt = np.roll(points, 1, axis=0), np.roll(points, -1, axis=0)
    chord, rel = nxt - prev, points - prev
    length = np.hypot(chord[:, 0], chord[:, 1])
    off = np.abs(chord[:, 0] * rel[:, 1] - chord[:, 1] * rel[:, 0])  # distance x length
    middle = (off <= tol * length) & (length > 1e-9) & hit & np.roll(hit, 1) & np.roll(hit, -1)
    if not cyclic:
        middle[[0, -1]] = False
    straight = middle | np.roll(middle, -1)  # the pair (k, k + 1) around a middle k or k + 1
    straight &= hit & np.roll(hit, -1)
    if not cyclic:
        straight[-1] = False
    return straight


def _inset(points: np.ndarray, straight: np.ndarray, resolution: float) -> np.ndarray:
    """The returns of straight pairs moved towards the sensor, square to their surface, by one
    ray spacing r sin(eps) of each: a corner hidden between two rays on a grazing surface, its
    face square to the surface, reaches at most that far out before the farther ray sees it."""
    n = len(points)
    on = straight | np.roll(straight, 1)
    if not on.any():
        return points
    idx = np.arange(n)
    ahead = np.where(straight, (idx + 1) % n, idx)
    behind = np.where(np.roll(straight, 1), (idx - 1) % n, idx)
    d = points[ahead] - points[behind]
    normal = np.column_stack([d[:, 1], -d[:, 0]])
    norm = np.hypot(normal[:, 0], normal[:, 1])
    normal = normal / np.where(norm > 0.0, norm, 1.0)[:, None]
    towards = np.einsum("ij,ij->i", normal, points) > 0.0  # the normal points away from us
    normal[towards] *= -1.0
    shift = np.hypot(points[:, 0], points[:, 1]) * np.sin(resolution)
    return np.where(on[:, None] & (norm[:, None] > 0.0), points + shift[:, None] * normal, points)


def _staircase(
    angle: np.ndarray,
    depth: np.ndarray,
    labels: np.ndarray,
    cyclic: bool,
    resolution: float,
    steep: float,
    straight: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Between runs, and between returns of a run that differ by more than ``steep`` ray
    spacings and do not lie on one straight surface (``straight``), add a point on the farther
    ray a ray spacing nearer than the nearer return. Also returns each point's ray, or -1."""
    n = len(depth)
    nxt = np.roll(np.arange(n), -1)
    nearer_is_next = depth[nxt] < depth
    q_angle = np.where(nearer_is_next, angle, angle[nxt])
    if cyclic:
        q_angle = np.where(q_angle < angle, q_angle + 2.0 * np.pi, q_angle)
    q_depth = np.minimum(depth, depth[nxt])
    spacing = q_depth * np.sin(resolution)
    between_runs = labels != labels[nxt]
    q_depth = np.where(between_runs, q_depth - spacing, q_depth)
    q_label = np.where(nearer_is_next, labels[nxt], labels)
    q_valid = between_runs | ((np.abs(depth - depth[nxt]) > steep * spacing) & ~straight)
    if not cyclic:
        q_valid[-1] = False
    a = np.column_stack([angle, q_angle]).ravel()
    d = np.column_stack([depth, q_depth]).ravel()
    lab = np.column_stack([labels, q_label]).ravel()
    ray = np.column_stack([np.arange(n), np.full(n, -1)]).ravel()
    keep = np.column_stack([np.ones(n, bool), q_valid]).ravel()
    return a[keep], d[keep], lab[keep], ray[keep]


def _chord_angles(a0: float, a1: float, step: float) -> np.ndarray:
    """End angles a0, a1 and grid angles k step in between, no piece under 0.3 step."""
    a0, a1 = float(a0), float(a1)
    grid = (k * step for k in range(math.ceil(a0 / step), math.floor(a1 / step) + 1))
    return np.array([a0, *(g for g in grid if g - a0 >= 0.3 * step and a1 - g >= 0.3 * step), a1])


def _blocks(labels: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) of each maximal block of equal labels."""
    change = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    starts = np.concatenate([[0], change])
    stops = np.concatenate([change, [len(labels)]])
    return list(zip(starts.tolist(), stops.tolist(), strict=True))


def _simplify_runs(points: list[np.ndarray], tol: float) -> list[np.ndarray]:
    """Douglas-Peucker (GEOS, end points kept) of every polyline with two or more points."""
    multi = [i for i, p in enumerate(points) if len(p) >= 2]
    out = list(points)
    if multi:
        coords = np.concatenate([points[i] for i in multi])
        index = np.repeat(np.arange(len(multi)), [len(points[i]) for i in multi])
        simple = shapely.simplify(
            shapely.linestrings(coords, indices=index), tol, preserve_topology=False
        )
        xy, which = shapely.get_coordinates(simple, return_index=True)
        for k, part in enumerate(row_views(xy, np.bincount(which).tolist())):
            out[multi[k]] = part
    return out


def _chord_lines(
    first: np.ndarray, second: np.ndarray, radius: float, offset: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Unit normals (nx, ny), offsets c and half angles of the chords from the angles ``first``
    to ``second`` at ``radius``, each line moved out along its bisector by ``offset``."""
    half = 0.5 * (second - first)
    mid = first + half
    return np.cos(mid), np.sin(mid), radius * np.cos(half) + offset, half


def _joints(
    nx: np.ndarray, ny: np.ndarray, c: np.ndarray, i: np.ndarray, j: np.ndarray
) -> np.ndarray:
    """Where the lines ``i`` meet the lines ``j`` (n . p = c)."""
    det = nx[i] * ny[j] - ny[i] * nx[j]
    return (
        np.column_stack([c[i] * ny[j] - c[j] * ny[i], nx[i] * c[j] - nx[j] * c[i]]) / det[:, None]
    )


def _pushed_out_ring(angles: np.ndarray, radius: float, offset: float) -> np.ndarray:
    """Ring vertices for the closed chain of chords between ``angles`` (the last one a full turn
    after the first) at ``radius``, moved out by ``offset``: where neighbouring lines meet.
    Eroding by ``offset`` then brings the chords back exactly."""
    nx, ny, c, _ = _chord_lines(angles[:-1], angles[1:], radius, offset)
    i = np.arange(len(c))
    return np.roll(_joints(nx, ny, c, i, (i + 1) % len(c)), 1, axis=0)


def _pushed_out_arcs(grids: list[np.ndarray], radius: float, offset: float) -> list[np.ndarray]:
    """Ring vertices for each open arc of chords between the angles of ``grids`` (two or more
    each) at ``radius``, moved out by ``offset``: where neighbouring lines meet and where the end
    lines meet the end rays. Eroding by ``offset`` then brings the chords back exactly."""
    if not grids:
        return []
    sizes = np.array([len(g) for g in grids])
    angles = np.concatenate(grids)
    first, last = np.cumsum(sizes) - sizes, np.cumsum(sizes) - 1  # each arc's end angles
    chord = np.delete(np.arange(len(angles) - 1), last[:-1])  # each chord's first angle
    nx, ny, c, half = _chord_lines(angles[chord], angles[chord + 1], radius, offset)
    first_chord, last_chord = first - np.arange(len(grids)), last - np.arange(1, len(grids) + 1)
    joint = np.delete(np.arange(len(chord) - 1), last_chord[:-1])  # each joint's first chord
    out = np.empty((len(angles), 2))
    out[first] = _polar(angles[first], c[first_chord] / np.cos(half[first_chord]))
    out[last] = _polar(angles[last], c[last_chord] / np.cos(half[last_chord]))
    inner = np.ones(len(angles), dtype=bool)
    inner[first], inner[last] = False, False
    out[inner] = _joints(nx, ny, c, joint, joint + 1)
    return row_views(out, sizes.tolist())


def _chords(grids: list[np.ndarray], radius: float) -> np.ndarray:
    """(n, 2, 2) chords at ``radius`` between neighbouring angles of each grid, none shorter
    than 1e-9."""
    if not grids:
        return np.empty((0, 2, 2))
    arc = _polar(np.concatenate(grids), np.full(1, radius))
    chords = np.stack([arc[:-1], arc[1:]], axis=1)
    between = np.cumsum([len(g) for g in grids[:-1]], dtype=int) - 1  # one grid's end to the next
    chords = np.delete(chords, between, axis=0)
    return chords[np.hypot(*(chords[:, 1] - chords[:, 0]).T) > 1e-9]


def free_boundary(
    offsets: np.ndarray,
    ranges: np.ndarray,
    hit: np.ndarray,
    range_max: float,
    resolution: float,
    cyclic: bool,
    settings: RegionSettings,
    range_offset: float = 0.0,
) -> Boundary:
    """Simplified boundary of the seen free space from one scan (sensor frame, see module doc).

    The ring carries the range chords moved out by ``range_offset`` (the erosion distance, so
    that the margin is not taken from the range); ``chords`` are the chords themselves.
    """
    pull = (0.5 + settings.steep_factor) * np.sin(resolution)
    depth = np.where(hit, ranges * (1.0 - pull), range_max)
    depth = _remove_peeks(depth, cyclic)
    hit = depth < range_max
    thr = np.maximum(
        settings.jump_threshold,
        settings.jump_factor * np.minimum(depth, np.roll(depth, -1)) * np.sin(resolution),
    )
    steep = np.abs(depth - np.roll(depth, -1)) > settings.steep_factor * np.minimum(
        depth, np.roll(depth, -1)
    ) * np.sin(resolution)
    straight = steep & _straight_pairs(_polar(offsets, depth), hit, cyclic, settings.simplify_tol)
    labels = _run_labels(depth, hit, cyclic, np.where(straight, np.inf, thr))
    a, d, lab, ray = _staircase(
        offsets, depth, labels, cyclic, resolution, settings.steep_factor, straight
    )
    is_hit = d < range_max
    if cyclic and len(lab) > 1:
        change = np.flatnonzero((lab != np.roll(lab, 1)) | (is_hit != np.roll(is_hit, 1)))
        if len(change):
            shift = change[0]
            a = np.concatenate([a[shift:], a[:shift] + 2.0 * np.pi])
            d, lab, is_hit, ray = (np.roll(v, -shift) for v in (d, lab, is_hit, ray))
    step = np.deg2rad(settings.max_chord_deg)
    reach = range_max * (1.0 - np.tan(0.5 * resolution))  # pulled in like the returns
    if cyclic and len(d) and not is_hit.any():
        grid = _chord_angles(a[0], a[0] + 2.0 * np.pi, step)
        arc = _polar(grid[:-1], np.full(1, reach))
        ring = _pushed_out_ring(grid, reach, range_offset)
        return Boundary(ring, (), np.stack([arc, np.roll(arc, -1, axis=0)], axis=1))
    block_key = lab * 2 + is_hit
    points = _polar(a, d)
    if straight.any():
        inset = _inset(_polar(offsets, depth), straight, resolution)
        on_ray = ray >= 0
        points[on_ray] = inset[ray[on_ray]]
    pieces: list[np.ndarray] = []
    run_index: list[int] = []
    arc_index: list[int] = []
    for start, stop in _blocks(block_key):
        if is_hit[start]:
            run_index.append(len(pieces))
            pieces.append(points[start:stop])
        else:
            arc_index.append(len(pieces))
            pieces.append(_chord_angles(a[start], a[stop - 1], step))  # for now, the arc's angles
    grids = [pieces[i] for i in arc_index]
    simple = _simplify_runs([pieces[i] for i in run_index], settings.simplify_tol)
    arcs = _pushed_out_arcs(grids, reach, range_offset)
    for i, line in zip(run_index + arc_index, simple + arcs, strict=True):
        pieces[i] = line
    ring = np.concatenate(pieces) if pieces else np.empty((0, 2))
    all_chords = _chords(grids, reach)
    return Boundary(ring, tuple(pieces[i] for i in run_index), all_chords)
