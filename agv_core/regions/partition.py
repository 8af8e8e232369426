"""Partition of the safe area into convex sub-regions (paper section 2, Fig. 3).

The safe area is swept around the sensor: rays through every vertex of the safe area cut it into
pieces, each bounded by two rays, a far line and either the sensor (a sector with its apex at the
sensor) or a near line (a piece behind an obstacle corner). A piece whose far line is a range
chord is an *opening*; one whose far line is an obstacle line (or shadow edge) pushed back by the
margin is a *triangle*, closed by an obstacle boundary. Neighbouring pieces with the same near and
far lines are merged, so each sub-region has 3 (sector) or 4 (behind a corner) lines, and
neighbours share a ray segment. Everything here is in the sensor frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon

__all__ = ["Cell", "neighbours", "partition", "shares_edge", "sides_meet"]

_ANGLE_EPS = 1e-9
_LENGTH_EPS = 1e-6


class Cell(NamedTuple):
    """One convex sub-region in the sensor frame: n . p <= c for every row of (normals, offsets).

    ``left`` and ``right`` are (ray index, near depth, far depth) of its two rays.
    """

    start: float
    stop: float
    kind: str
    vertices: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray
    apex: bool
    left: tuple[int, float, float]
    right: tuple[int, float, float]
    area: float

    @property
    def far_chain(self) -> np.ndarray:
        """The far side's vertices, from the start ray to the stop ray."""
        return self.vertices[1:] if self.apex else self.vertices[1:3]

    @property
    def bisector(self) -> np.ndarray:
        mid = 0.5 * (self.start + self.stop)
        return np.array([np.cos(mid), np.sin(mid)])


def _edges(safe: Polygon | MultiPolygon) -> np.ndarray:
    """All boundary edges of the safe area as an (E, 4) array."""
    rings = shapely.get_rings(shapely.get_parts(safe))
    coords, idx = shapely.get_coordinates(rings, return_index=True)
    same = idx[1:] == idx[:-1]
    edges = np.hstack([coords[:-1], coords[1:]])[same]
    length = np.hypot(edges[:, 2] - edges[:, 0], edges[:, 3] - edges[:, 1])
    return edges[length > 1e-9]


def _lines(edges: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit normal, offset and a shared id for collinear edges (n . p = c).

    Collinear edges (normals equal to 1e-9, offsets to 1e-7) get one id by rounding; a pair that
    straddles a rounding step keeps two ids, which only leaves two pieces unmerged.
    """
    d = edges[:, 2:] - edges[:, :2]
    n = np.column_stack([d[:, 1], -d[:, 0]]) / np.hypot(d[:, 0], d[:, 1])[:, None]
    c = np.einsum("ij,ij->i", n, edges[:, :2])
    flip = (c < -1e-12) | ((np.abs(c) <= 1e-12) & (n[:, 0] < 0))
    n[flip], c[flip] = -n[flip], -c[flip]
    key = np.column_stack([np.round(n * 1e9), np.round(c * 1e7)]).tolist()
    seen: dict[tuple[float, ...], int] = {}
    ids = [seen.setdefault(tuple(k), len(seen)) for k in key]
    return n, c, np.array(ids, dtype=np.intp)


def _range_lines(edges: np.ndarray, chords: np.ndarray, inset: float) -> np.ndarray:
    """Which edges lie on a range chord moved in by ``inset`` (both end points on its line)."""
    if len(chords) == 0 or len(edges) == 0:
        return np.zeros(len(edges), bool)
    d = chords[:, 1] - chords[:, 0]
    cn = np.column_stack([d[:, 1], -d[:, 0]]) / np.hypot(d[:, 0], d[:, 1])[:, None]
    cn *= np.sign(np.einsum("ij,ij->i", cn, chords[:, 0]))[:, None]
    cc = np.einsum("ij,ij->i", cn, chords[:, 0]) - inset
    res0 = np.abs(edges[:, :2] @ cn.T - cc)
    res1 = np.abs(edges[:, 2:] @ cn.T - cc)
    return np.any((res0 < 1e-6) & (res1 < 1e-6), axis=1)


def _critical_angles(edges: np.ndarray, fov: float, cyclic: bool) -> np.ndarray:
    v = edges[:, :2]
    v = v[np.hypot(v[:, 0], v[:, 1]) > 1e-9]
    phi = np.arctan2(v[:, 1], v[:, 0])
    if not cyclic:
        half = 0.5 * fov
        phi = np.clip(phi[np.abs(phi) <= half + _ANGLE_EPS], -half, half)
        phi = np.concatenate([phi, [-half, half]])
    phi = np.sort(phi)
    return phi[np.concatenate([[True], np.diff(phi) > _ANGLE_EPS])]


def _crossings(edges: np.ndarray, mid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every crossing of a probe ray with an edge as (ray, edge), by ray, then by distance."""
    ux, uy = np.cos(mid)[:, None], np.sin(mid)[:, None]
    px, py = edges[:, 0], edges[:, 1]
    dx, dy = edges[:, 2] - px, edges[:, 3] - py
    den = ux * dy - uy * dx
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = (px * uy - py * ux) / den
        ray, edge = np.nonzero((lam >= 0.0) & (lam <= 1.0))  # the ray's line meets the edge
        den = den[ray, edge]
        t = (px * dy - py * dx)[edge] / den
    ok = (np.abs(den) > 1e-15) & (t > 1e-9)
    ray, edge, t = ray[ok], edge[ok], t[ok]
    order = np.lexsort((t, ray))
    return ray[order], edge[order]


def _cells(
    runs: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    n: np.ndarray,
    c: np.ndarray,
    is_range: np.ndarray,
    n_wedges: int,
    cyclic: bool,
) -> list[Cell]:
    """Vertices and half-planes of every run of wedges (k0, k1, near edge or -1, far edge).

    Line normals point away from the sensor (offset >= 0), so a piece is n.p <= c for its far
    line and n.p >= c for its near line; the two rays bound it to its wedge.
    """
    k0, k1, near, far = runs.T
    start = lo[k0]
    stop = hi[k1] + np.where(k1 < k0, 2.0 * np.pi, 0.0)
    ua = np.column_stack([np.cos(start), np.sin(start)])
    ub = np.column_stack([np.cos(stop), np.sin(stop)])
    nf, cf = n[far], c[far]
    f_a = cf / np.einsum("ij,ij->i", nf, ua)
    f_b = cf / np.einsum("ij,ij->i", nf, ub)
    apex = near < 0
    nn, cn = n[np.maximum(near, 0)], c[np.maximum(near, 0)]
    with np.errstate(divide="ignore", invalid="ignore"):
        n_a = np.where(apex, 0.0, np.minimum(cn / np.einsum("ij,ij->i", nn, ua), f_a))
        n_b = np.where(apex, 0.0, np.minimum(cn / np.einsum("ij,ij->i", nn, ub), f_b))
    verts = np.stack(
        [n_a[:, None] * ua, f_a[:, None] * ua, f_b[:, None] * ub, n_b[:, None] * ub], axis=1
    )
    normals = np.stack(
        [
            np.column_stack([ua[:, 1], -ua[:, 0]]),
            np.column_stack([-ub[:, 1], ub[:, 0]]),
            nf,
            -nn,
        ],
        axis=1,
    )
    zero = np.zeros(len(runs))
    offsets = np.column_stack([zero, zero, cf, -cn])
    span = np.sin(stop - start)
    area = 0.5 * span * (f_a * f_b - n_a * n_b)
    right_ray = (k1 + 1) % n_wedges if cyclic else k1 + 1
    kinds = ["opening" if r else "triangle" for r in is_range[far].tolist()]
    lefts = zip(k0.tolist(), n_a.tolist(), f_a.tolist(), strict=True)
    rights = zip(right_ray.tolist(), n_b.tolist(), f_b.tolist(), strict=True)
    sector = (list(verts[:, :3]), list(normals[:, :3]), list(offsets[:, :3]))  # 3 lines
    corner = (list(verts), list(normals), list(offsets))  # 4 lines, behind a corner
    angles = zip(start.tolist(), stop.tolist(), strict=True)
    rows = zip(angles, apex.tolist(), kinds, lefts, rights, area.tolist(), strict=True)
    out = []
    for i, ((a, b), ap, kind, left, right, size) in enumerate(rows):
        v, nv, cv = sector if ap else corner
        out.append(Cell(a, b, kind, v[i], nv[i], cv[i], ap, left, right, size))
    return out


def _pieces(
    ray: np.ndarray, edge: np.ndarray, n_wedges: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(wedge, near edge or -1, far edge) of each interval inside the safe area, by wedge and
    distance: along a probe ray the crossings alternate between leaving and entering the safe
    area, and with an odd number of them the sensor is inside."""
    count = np.bincount(ray, minlength=n_wedges)
    rank = np.arange(len(ray)) - (np.cumsum(count) - count)[ray]
    is_far = (rank + count[ray]) % 2 == 1
    near = np.where(rank > 0, np.concatenate(([-1], edge[:-1])), -1)  # the crossing before
    return ray[is_far], near[is_far], edge[is_far]


def _runs(
    wedge: np.ndarray, near: np.ndarray, far: np.ndarray, line_id: np.ndarray
) -> list[list[int]]:
    """Runs of neighbouring wedges whose pieces have the same near and far lines, as [first
    wedge, last wedge, near edge, far edge] (the edges of the run's first wedge)."""
    n_ids = int(line_id.max()) + 1 if len(line_id) else 1
    key = np.where(near < 0, 0, line_id[near] + 1) * n_ids + line_id[far]
    runs: list[list[int]] = []
    open_runs: dict[int, int] = {}  # the runs through the previous wedge, by their lines
    now: dict[int, int] = {}
    current = -2
    for k, e_near, e_far, lines in zip(
        wedge.tolist(), near.tolist(), far.tolist(), key.tolist(), strict=True
    ):
        if k != current:
            open_runs = now if k == current + 1 else {}
            now, current = {}, k
        run = open_runs.get(lines)
        if run is None:
            run = len(runs)
            runs.append([k, k, e_near, e_far])
        else:
            runs[run][1] = k
        now[lines] = run
    return runs


def partition(
    safe: Polygon | MultiPolygon, chords: np.ndarray, inset: float, fov: float, cyclic: bool
) -> tuple[Cell, ...]:
    """Sweep the safe area (sensor frame) into convex cells.

    A cell whose far line is one of the range ``chords`` moved in by ``inset`` (the erosion
    distance) is an opening.
    """
    if safe.is_empty:
        return ()
    edges = _edges(safe)
    n, c, line_id = _lines(edges)
    is_range = _range_lines(edges, chords, inset)
    crit = _critical_angles(edges, fov, cyclic)
    lo, hi = crit[:-1], crit[1:]
    if cyclic:
        lo, hi = np.append(lo, crit[-1]), np.append(hi, crit[0] + 2.0 * np.pi)
    n_wedges = len(lo)
    mid = 0.5 * (lo + hi)
    runs = _runs(*_pieces(*_crossings(edges, mid), n_wedges), line_id)
    if cyclic and n_wedges > 1:
        runs = _merge_wrap(runs, line_id, lo, hi, n_wedges)

    if not runs:
        return ()
    return tuple(_cells(np.array(runs), lo, hi, n, c, is_range, n_wedges, cyclic))


def _merge_wrap(
    runs: list[list[int]],
    line_id: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    n_wedges: int,
) -> list[list[int]]:
    """Full circle: join a run ending in the last wedge with one starting in the first wedge."""

    def key(run: list[int]) -> tuple[int, int]:
        near, far = run[2], run[3]
        return (-1 if near < 0 else int(line_id[near]), int(line_id[far]))

    tail = {key(r): i for i, r in enumerate(runs) if r[1] == n_wedges - 1}
    drop = set()
    for j, r in enumerate(runs):
        if r[0] != 0 or key(r) not in tail:
            continue
        i = tail[key(r)]
        span = (hi[r[1]] + 2.0 * np.pi) - lo[runs[i][0]]
        if i == j or span >= np.pi - 1e-6:
            continue
        runs[i] = [runs[i][0], r[1], runs[i][2], runs[i][3]]
        drop.add(j)
    return [r for j, r in enumerate(runs) if j not in drop]


Side = tuple[int, float, float]


def sides_meet(left: Side, right: Side, other_left: Side, other_right: Side) -> bool:
    """True if two pieces, given by their (ray, near, far) sides, share a ray segment."""
    for x, y in ((right, other_left), (other_right, left)):
        if x[0] == y[0] and _overlap(x[1], x[2], y[1], y[2]) > _LENGTH_EPS:
            return True
    return False


def _overlap(a0: float, a1: float, b0: float, b1: float) -> float:
    """min(a1, b1) - max(a0, b0): the overlap of two segments of a ray (< 0: none)."""
    return (b1 if b1 < a1 else a1) - (b0 if b0 > a0 else a0)  # as min() and max() pick


def shares_edge(a: Cell, b: Cell) -> bool:
    """True if the cells lie on either side of one ray and overlap along it."""
    return sides_meet(a.left, a.right, b.left, b.right)


def neighbours(cells: Sequence[Cell]) -> tuple[tuple[int, ...], ...]:
    """Cells that share a ray segment of positive length."""
    by_left: dict[int, list[tuple[int, float, float]]] = {}
    for j, cell in enumerate(cells):
        ray, b0, b1 = cell.left
        by_left.setdefault(ray, []).append((j, b0, b1))
    nb: list[set[int]] = [set() for _ in cells]
    for i, cell in enumerate(cells):
        ray, a0, a1 = cell.right
        for j, b0, b1 in by_left.get(ray, ()):
            if j != i and _overlap(a0, a1, b0, b1) > _LENGTH_EPS:
                nb[i].add(j)
                nb[j].add(i)
    return tuple(tuple(sorted(s)) for s in nb)
