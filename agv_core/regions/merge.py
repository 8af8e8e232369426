"""Merging thin neighbouring pieces into fewer, larger ones (paper section 2, Fig. 3).

The sweep gives one piece per edge of the safe area; around a rounded obstacle, a mitred corner or
where vertices of different obstacles fall at nearly the same angle, that means thin pieces, and a
sequence would need one phase for each. Three steps reduce them:

1. Dead-end slivers under 0.5 m^2 (one neighbour at most) are dropped.
2. Runs of neighbouring obstacle pieces of one kind (sectors with the sensor as apex, or pieces
   behind a corner) are replaced, greedily from right to left, by one piece with the same two
   outer rays, a far line that keeps all their far vertices beyond it and, behind a corner, a
   near line that keeps all their near vertices before it. Such lines are edges of the convex
   hulls of those vertices; the one enclosing the most area is taken. The merged piece lies
   inside the pieces it replaces; a merge is accepted while it loses at most ``max_loss`` of
   their area (or 0.5 m^2) and keeps every outside neighbour.
3. Opening sectors are joined in bins of two chords (4 lines), the bin ahead centred on the
   heading; openings are not merged otherwise, so their chords stay short.

Everything here is in the sensor frame.
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Sequence

import numpy as np

from agv_core.regions.partition import Cell, neighbours, shares_edge, sides_meet

__all__ = ["merge_pieces", "pair_openings", "prune_slivers"]

_MIN_LOSS = 0.5


Line = tuple[tuple[float, float], float, float, float]
Polar = tuple[float, float, float]  # angle, x, y
_Node = tuple[float, float, "_Node | None"]  # x, y and the node below: a persistent stack


def _push(top: _Node | None, x: float, y: float, turn: float) -> _Node | None:
    """One step of the monotone hull chain: pop the points the new one turns past, push it
    (unless it repeats the top within 1e-7). Right turns (turn=-1) face the sensor."""
    if top is not None and abs(x - top[0]) + abs(y - top[1]) < 1e-7:
        return top
    while top is not None and top[2] is not None:
        bx, by, below = top
        ax, ay = below[0], below[1]
        if turn * ((bx - ax) * (y - by) - (by - ay) * (x - bx)) <= 0.0:
            top = below
        else:
            break
    return (x, y, top)


class _Hull:
    """The far (or near) vertices of a growing group of pieces, sorted by angle (then by
    distance, nearest first for the far line), with the hull chain of every prefix.

    The chains share their nodes (``_Node``), so adding the next piece's vertices, which go in
    at the end of the angles but one, redoes the chain only from where they go in.
    """

    def __init__(self, far: bool) -> None:
        self.far = far
        self._sign = 1.0 if far else -1.0
        self._keys: list[tuple[float, float]] = []
        self._points: list[tuple[float, float]] = []
        self._tops: list[_Node | None] = []  # the chain of each prefix of the points

    def add(self, points: list[Polar]) -> None:
        """Insert points in order (after the equal ones: a stable sort of all points so far)."""
        keys, tops, first = self._keys, self._tops, len(self._keys)
        for angle, x, y in points:
            key = (angle, self._sign * (x**2 + y**2))
            i = bisect.bisect_right(keys, key)
            keys.insert(i, key)
            self._points.insert(i, (x, y))
            if i < first:
                first = i
        del tops[first:]
        top = tops[-1] if tops else None
        for x, y in self._points[first:]:
            top = _push(top, x, y, -self._sign)
            tops.append(top)

    def chain(self) -> list[tuple[float, float]]:
        """Hull chain of all the points, in angle order."""
        out = []
        node = self._tops[-1] if self._tops else None
        while node is not None:
            out.append((node[0], node[1]))
            node = node[2]
        out.reverse()
        return out


def _polar_points(cell: Cell, rows: tuple[int, int]) -> list[Polar]:
    """Two vertices of a piece with their angles, the start and stop rays' angles exact."""
    vertices = cell.vertices.tolist()
    (x0, y0), (x1, y1) = vertices[rows[0]], vertices[rows[1]]
    return [(cell.start, x0, y0), (cell.stop, x1, y1)]


def _support_line(hull: _Hull, start: float, stop: float) -> Line | None:
    """Far line (all points beyond it, largest triangle) or near line (all before, smallest).

    Returns the unit normal (pointing away from the sensor), offset and depths at start, stop.
    """
    sign = 1.0 if hull.far else -1.0
    ca, sa, cb, sb = math.cos(start), math.sin(start), math.cos(stop), math.sin(stop)
    best: Line | None = None
    best_value = -math.inf
    for (x0, y0), (x1, y1) in itertools.pairwise(hull.chain()):
        length = math.hypot(x1 - x0, y1 - y0)
        nx, ny = (y1 - y0) / length, (x0 - x1) / length
        c = nx * x0 + ny * y0
        if c < 0.0:
            nx, ny, c = -nx, -ny, -c
        pa, pb = nx * ca + ny * sa, nx * cb + ny * sb
        if pa <= 1e-12 or pb <= 1e-12:
            continue
        da, db = c / pa, c / pb
        if sign * da * db > best_value:
            best, best_value = ((nx, ny), c, da, db), sign * da * db
    return best


def _far_near(
    group: Sequence[Cell], far_hull: _Hull, near_hull: _Hull
) -> tuple[Line, Line | None] | None:
    """Far (and, behind a corner, near) line of the merged piece, or None if there is none."""
    start, stop = group[0].start, group[-1].stop
    if stop - start >= math.pi - 0.05:
        return None
    far = _support_line(far_hull, start, stop)
    if far is None or group[0].apex:
        return None if far is None else (far, None)
    near = _support_line(near_hull, start, stop)
    if near is None or near[2] >= far[2] - 1e-6 or near[3] >= far[3] - 1e-6:
        return None
    return far, near


def _piece_area(group: Sequence[Cell], far: Line, near: Line | None) -> float:
    span = math.sin(group[-1].stop - group[0].start)
    return 0.5 * span * (far[2] * far[3] - (near[2] * near[3] if near else 0.0))


def _merged(group: Sequence[Cell], far: Line, near: Line | None) -> Cell:
    """The piece over the group's outer rays bounded by ``far`` (and ``near``)."""
    start, stop = group[0].start, group[-1].stop
    ua, ub = (
        np.array([math.cos(start), math.sin(start)]),
        np.array([math.cos(stop), math.sin(stop)]),
    )
    normals = [[ua[1], -ua[0]], [-ub[1], ub[0]], list(far[0])]
    offsets = [0.0, 0.0, far[1]]
    n_a = n_b = 0.0
    if near is None:
        verts = np.array([[0.0, 0.0], far[2] * ua, far[3] * ub])
    else:
        n_a, n_b = near[2], near[3]
        normals.append([-near[0][0], -near[0][1]])
        offsets.append(-near[1])
        verts = np.array([n_a * ua, far[2] * ua, far[3] * ub, n_b * ub])
    return Cell(
        start=start,
        stop=stop,
        kind="triangle",
        vertices=verts,
        normals=np.array(normals),
        offsets=np.array(offsets),
        apex=near is None,
        left=(group[0].left[0], n_a, far[2]),
        right=(group[-1].right[0], n_b, far[3]),
        area=_piece_area(group, far, near),
    )


def _chains(cells: Sequence[Cell], nb: Sequence[Sequence[int]]) -> list[list[int]]:
    """Runs of obstacle pieces of one kind, each next one across the previous one's right ray."""

    def successor(i: int) -> int | None:
        ray, a0, a1 = cells[i].right
        best, overlap = None, 0.0
        for j in nb[i]:
            cj = cells[j]
            if cj.kind == "triangle" and cj.apex == cells[i].apex and cj.left[0] == ray:
                o = min(a1, cj.left[2]) - max(a0, cj.left[1])
                if o > overlap:
                    best, overlap = j, o
        return best

    order = sorted(
        (i for i, c in enumerate(cells) if c.kind == "triangle"), key=lambda i: cells[i].start
    )
    used: set[int] = set()
    chains = []
    for i in order:
        if i in used:
            continue
        chain = [i]
        used.add(i)
        j = successor(i)
        while j is not None and j not in used:
            chain.append(j)
            used.add(j)
            j = successor(j)
        chains.append(chain)
    return chains


def _try_merge(
    group: Sequence[Cell],
    hulls: tuple[_Hull, _Hull],
    area: float,
    outside: Sequence[Cell],
    max_loss: float,
) -> tuple[Line, Line | None] | None:
    """Lines of the merged piece of ``group`` (of total ``area``) if it loses little area and
    keeps every ``outside`` neighbour, else None."""
    lines = _far_near(group, *hulls)
    if lines is None:
        return None
    if _piece_area(group, *lines) < area - max(max_loss * area, _MIN_LOSS):
        return None
    far, near = lines
    left = (group[0].left[0], near[2] if near else 0.0, far[2])
    right = (group[-1].right[0], near[3] if near else 0.0, far[3])
    if all(sides_meet(left, right, cell.left, cell.right) for cell in outside):
        return lines
    return None


def _greedy(
    cells: Sequence[Cell], nb: Sequence[Sequence[int]], chain: list[int], max_loss: float
) -> list[tuple[int, int, tuple[Line, Line | None] | None]]:
    """Split a chain into groups (first, end, lines) from its start, each as long as accepted."""
    groups = []
    g0 = 0
    while g0 < len(chain):
        end, best = g0 + 1, None
        first = cells[chain[g0]]
        hulls = (_Hull(far=True), _Hull(far=False))
        hulls[0].add(_polar_points(first, (1, 2)))
        if not first.apex:
            hulls[1].add(_polar_points(first, (0, 3)))
        group, area = [first], 0.0 + first.area  # summed in order, as sum() would
        members, outside = {chain[g0]}, set(nb[chain[g0]])
        for g1 in range(g0 + 2, len(chain) + 1):
            new = cells[chain[g1 - 1]]
            hulls[0].add(_polar_points(new, (1, 2)))
            if not new.apex:
                hulls[1].add(_polar_points(new, (0, 3)))
            group.append(new)
            area += new.area
            members.add(chain[g1 - 1])
            outside.update(nb[chain[g1 - 1]])
            outside -= members
            lines = _try_merge(group, hulls, area, [cells[j] for j in outside], max_loss)
            if lines is None:
                break
            end, best = g1, lines
        groups.append((g0, end, best))
        g0 = end
    return groups


def prune_slivers(
    cells: Sequence[Cell], min_area: float
) -> tuple[list[Cell], tuple[tuple[int, ...], ...]]:
    """Drop pieces smaller than ``min_area`` that have at most one neighbour (dead-end slivers)."""
    cells, nb = list(cells), neighbours(cells)
    while True:
        drop = {i for i, c in enumerate(cells) if len(nb[i]) <= 1 and c.area < min_area}
        if not drop:
            return cells, nb
        cells = [c for i, c in enumerate(cells) if i not in drop]
        nb = _renumbered(nb, drop)


def _renumbered(nb: Sequence[Sequence[int]], drop: set[int]) -> tuple[tuple[int, ...], ...]:
    """The neighbours left among the cells that remain after dropping ``drop``, renumbered
    (being neighbours depends only on the two cells)."""
    new = {i: k for k, i in enumerate(i for i in range(len(nb)) if i not in drop)}
    return tuple(tuple(new[j] for j in nb[i] if j in new) for i in new)


def _chord_of(cell: Cell) -> tuple[float, float, float]:
    """Normal (x, y) and offset of an opening sector's range chord."""
    (nx, ny), c = cell.normals[2].tolist(), float(cell.offsets[2])
    return nx, ny, c


def _same_normal(a: tuple[float, float, float], b: tuple[float, float, float]) -> bool:
    return max(abs(a[0] - b[0]), abs(a[1] - b[1])) <= 1e-9


def _opening_pair(group: Sequence[Cell]) -> Cell | None:
    """Neighbouring opening sectors as one sector with their (at most two) chords."""
    chords = [_chord_of(cell) for cell in group]
    lines: list[int] = []  # the first cell on each chord line
    for i, chord in enumerate(chords):
        last = chords[lines[-1]] if lines else None
        if last is None or not _same_normal(last, chord) or abs(last[2] - chord[2]) > 1e-7:
            lines.append(i)
    if len(lines) > 2 or group[-1].stop - group[0].start >= np.pi - 0.05:
        return None
    verts = [np.zeros(2), group[0].vertices[1]]
    if len(lines) == 2:  # the joint of the two chords
        i = [i for i in range(len(group) - 1) if _same_normal(chords[i], chords[lines[0]])][-1]
        verts.append(group[i].vertices[2])
    verts.append(group[-1].vertices[2])
    first, last = group[0], group[-1]
    return Cell(
        start=first.start,
        stop=last.stop,
        kind="opening",
        vertices=np.array(verts),
        normals=np.vstack(
            [
                first.normals[:2] * [[1], [0]] + last.normals[:2] * [[0], [1]],
                [group[i].normals[2] for i in lines],
            ]
        ),
        offsets=np.array([0.0, 0.0, *[group[i].offsets[2] for i in lines]]),
        apex=True,
        left=first.left,
        right=last.right,
        area=sum(c.area for c in group),
    )


def pair_openings(
    cells: Sequence[Cell], nb: Sequence[Sequence[int]], step: float
) -> tuple[list[Cell], tuple[tuple[int, ...], ...]]:
    """Join opening sectors within one bin [(2k - 1) step, (2k + 1) step] of the heading.

    The range chords lie on a grid of ``step``, so each bin holds two chords and the bin straight
    ahead is centred on the heading.
    """
    sectors = sorted(
        (i for i, c in enumerate(cells) if c.apex and c.kind == "opening"),
        key=lambda i: cells[i].start,
    )
    bins: dict[int, list[list[int]]] = {}
    for i in sectors:
        k = math.floor((0.5 * (cells[i].start + cells[i].stop) + step) / (2.0 * step))
        runs = bins.setdefault(k, [])
        if runs and cells[runs[-1][-1]].right[0] == cells[i].left[0]:
            runs[-1].append(i)
        else:
            runs.append([i])
    merged: dict[int, Cell] = {}
    drop: set[int] = set()
    for runs in bins.values():
        for run in runs:
            if len(run) < 2:
                continue
            cell = _opening_pair([cells[i] for i in run])
            outside = {j for i in run for j in nb[i]} - set(run)
            if cell is not None and all(shares_edge(cell, cells[j]) for j in outside):
                merged[run[0]] = cell
                drop.update(run[1:])
    if not merged:
        return list(cells), tuple(tuple(x) for x in nb)
    out = [merged.get(i, c) for i, c in enumerate(cells) if i not in drop]
    return out, neighbours(out)


def merge_pieces(
    cells: Sequence[Cell], max_loss: float
) -> tuple[list[Cell], tuple[tuple[int, ...], ...]]:
    """Greedy merge along each run of obstacle pieces; returns the cells and their neighbours."""
    cells, nb = prune_slivers(cells, _MIN_LOSS)
    if max_loss <= 0.0:
        return cells, nb
    merged: dict[int, Cell] = {}
    drop: set[int] = set()
    for chain in _chains(cells, nb):
        for g0, end, best in _greedy(cells, nb, chain, max_loss):
            if best is not None:
                merged[chain[g0]] = _merged([cells[i] for i in chain[g0:end]], *best)
                drop.update(chain[g0 + 1 : end])
    if not merged:
        return cells, nb
    out = [merged.get(i, c) for i, c in enumerate(cells) if i not in drop]
    return out, neighbours(out)
