"""The LIDAR data processor: scan -> safe region (paper section 2, Figs. 2-4).

line simplification -> safety margin -> partition into sub-regions -> feasibility -> sequences.
The partition is swept from the sensor, or from a point just inside the safe area when the truck
stands on its edge (``origin``).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from functools import cached_property

import numpy as np
import shapely
import shapely.affinity

from agv_core.regions.feasibility import (
    bounding,
    braking_speeds,
    braking_turns,
    reachable,
    turns_reach,
)
from agv_core.regions.margin import erode, fov_wedge, free_polygon
from agv_core.regions.merge import merge_pieces, pair_openings
from agv_core.regions.origin import shifted, sweep_origin
from agv_core.regions.partition import Cell, partition
from agv_core.regions.sequences import direction_score, rank_sequences, shortest_paths
from agv_core.regions.settings import RegionSettings
from agv_core.regions.simplify import free_boundary
from agv_core.regions.types import SafeRegion, SubRegion, readonly, row_views
from agv_core.sensing.lidar import Scan

__all__ = ["process", "safe_area"]

TURN_STEP = 2.0  # [m]: spacing of the points of the reach test's braking turns
NEAR_TOL = 0.05  # [m]: sub-regions this much farther from the sensor count as as near


def _rotation(heading: float) -> np.ndarray:
    c, s = np.cos(heading), np.sin(heading)
    return np.array([[c, -s], [s, c]])


def _to_world(points: np.ndarray, sensor: np.ndarray, rot: np.ndarray) -> np.ndarray:
    return points @ rot.T + sensor


def _sub_regions(
    cells: Sequence[Cell],
    nb: Sequence[tuple[int, ...]],
    feasible: Sequence[bool],
    sensor: np.ndarray,
    rot: np.ndarray,
) -> tuple[SubRegion, ...]:
    """World-frame sub-regions: A x + B y <= C with the normals rotated and offsets shifted.

    Vertices that repeat the one before (a sector's apex at a corner) are left out."""
    if not cells:
        return ()
    verts = np.concatenate([c.vertices for c in cells])
    sizes = [len(c.vertices) for c in cells]
    previous = np.arange(-1, len(verts) - 1)
    first = np.cumsum(sizes) - sizes
    previous[first] = first + np.array(sizes) - 1  # each polygon's last vertex
    keep = np.hypot(*(verts - verts[previous]).T) > 1e-9
    world = _to_world(verts, sensor, rot)[keep]
    normals = np.concatenate([c.normals for c in cells]) @ rot.T
    offsets = np.concatenate([c.offsets for c in cells]) + normals @ sensor
    for fresh in (world, normals, offsets):  # the sub-regions' arrays are read-only views
        fresh.flags.writeable = False
    kept = np.add.reduceat(keep, first).tolist()
    lines = [len(c.offsets) for c in cells]
    return tuple(
        SubRegion(
            index=i,
            kind="opening" if cell.kind == "opening" else "triangle",
            vertices=v,
            A=n[:, 0],
            B=n[:, 1],
            C=c,
            neighbours=nb[i],
            feasible=bool(feasible[i]),
        )
        for i, (cell, v, n, c) in enumerate(
            zip(
                cells,
                row_views(world, kept),
                row_views(normals, lines),
                row_views(offsets, lines),
                strict=True,
            )
        )
    )


def _contains_angle(cell: Cell, angle: float) -> bool:
    return any(cell.start - 1e-12 <= a <= cell.stop + 1e-12 for a in (angle, angle + 2 * np.pi))


def _first(cells: Sequence[Cell]) -> int | None:
    """The sub-region the truck is in and facing, else the nearest one straight ahead, else the
    nearest one."""
    if not cells:
        return None
    ahead = [i for i, c in enumerate(cells) if _contains_angle(c, 0.0)]
    at_sensor = [i for i in ahead if cells[i].apex]
    if at_sensor:
        return min(at_sensor, key=lambda i: abs(0.5 * (cells[i].start + cells[i].stop)))
    if ahead:
        return min(ahead, key=lambda i: _near_depth(cells[i], 0.0))
    return min(range(len(cells)), key=lambda i: float(np.hypot(*cells[i].vertices.T).min()))


def _nearest(cells: Sequence[Cell]) -> int | None:
    """The sub-region nearest to the sensor (sensor frame); of those within NEAR_TOL of it, the
    one that holds the heading from the sweep's origin, else the largest: with the sweep started
    beside the truck (``origin``) the truck stands in it, or just outside the safe area."""
    if not cells:
        return None
    sensor = shapely.Point(0.0, 0.0)
    gaps = [shapely.Polygon(c.vertices).distance(sensor) for c in cells]
    near = [i for i, g in enumerate(gaps) if g <= min(gaps) + NEAR_TOL]
    return min(near, key=lambda i: (not _contains_angle(cells[i], 0.0), -cells[i].area, i))


def _near_depth(cell: Cell, angle: float) -> float:
    u = np.array([np.cos(angle), np.sin(angle)])
    n, c = -cell.normals[3], -cell.offsets[3]
    return float(c / (n @ u))


def _goal_direction(
    goal: Sequence[float] | None, sensor: np.ndarray, rot: np.ndarray
) -> np.ndarray:
    if goal is None:
        return np.array([1.0, 0.0])
    g = np.asarray(goal, dtype=float).reshape(-1)
    if g.shape != (2,) or not np.all(np.isfinite(g)):
        raise ValueError(f"goal: expected finite (x, y), got {goal}")
    local = (g - sensor) @ rot
    return local if np.hypot(*local) > 1e-9 else np.array([1.0, 0.0])


def _relative_offsets(scan: Scan) -> np.ndarray:
    """Ray directions relative to the heading; they must sweep the whole field of view."""
    offsets = np.mod(scan.angles - scan.heading + np.pi, 2.0 * np.pi) - np.pi
    if scan.params.full_circle:
        return offsets
    half, step = np.deg2rad(scan.params.fov_deg) / 2, np.deg2rad(scan.params.resolution_deg)
    if len(offsets) < 2 or np.any(np.diff(offsets) <= 0.0):
        raise ValueError("Scan.angles: need two or more rays, counter-clockwise")
    if offsets[0] > -half + step + 1e-9 or offsets[-1] < half - step - 1e-9:
        raise ValueError("Scan.angles: the rays must span the field of view")
    return offsets


def _empty(scan: Scan, settings: RegionSettings, radius: float) -> SafeRegion:
    return SafeRegion((), None, (), (), (), settings.margin, radius, scan.pose)


def _feasible(cells: Sequence[Cell], openings: list[int], radius: float) -> list[bool]:
    """Openings outside the turning circles at this speed; triangles are always True."""
    feasible = [True] * len(cells)
    verdicts = reachable([cells[i].vertices for i in openings], radius)
    for i, ok in zip(openings, verdicts, strict=True):
        feasible[i] = ok
    return feasible


class _BrakingTurns:
    """The tightest turns of the braking family (``feasibility``), made when first needed, and
    which of their points lie in which runs of cells (within ``reach_tol``), per side. Only
    the points where a turn still bounds the others (``feasibility.bounding``) are kept. The
    verdict for a run is kept too: openings behind one sub-region share its run."""

    def __init__(
        self, cells: Sequence[Cell], settings: RegionSettings, speed: float, accel: float,
        length: float,
    ) -> None:  # fmt: skip
        self._cells, self._settings = cells, settings
        self._speed, self._accel, self._length = speed, accel, length
        self._inside: dict[tuple[float, tuple[int, ...]], np.ndarray] = {}
        self._mirrored: dict[float, np.ndarray] = {}
        self._reached: dict[tuple[int, ...], bool] = {}

    @cached_property
    def _turns(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Points, bounding mask and polar angles of the left turns, (levels, n)."""
        s = self._settings
        duration = self._length / max(self._speed, 1.0)
        dt = max(TURN_STEP / max(self._speed, 1.0), duration / 400)
        t = np.arange(0.0, duration, dt)
        levels = np.linspace(s.brake_decel, 0.0, int(s.brake_levels))
        speeds, decels = braking_speeds(self._speed, t, levels, s.brake_jerk, self._accel)
        points, valid = braking_turns(speeds, s.turning_radii(speeds, decels), dt)
        theta = np.arctan2(points[..., 1], points[..., 0])
        keep = bounding(theta, valid)
        n = int(keep.sum(axis=1).max())
        return points[:, :n], keep[:, :n], theta[:, :n]

    def _points(self, side: float) -> np.ndarray:
        """The turns' points on one side (1: left, -1: right, the mirror images)."""
        if side not in self._mirrored:
            self._mirrored[side] = self._turns[0] * np.array([1.0, side])
        return self._mirrored[side]

    def _in_run(self, side: float, run: tuple[int, ...]) -> np.ndarray:
        if (side, run) not in self._inside:
            c = self._cells[run[-1]]
            within = self._points(side) @ c.normals.T <= c.offsets + self._settings.reach_tol
            inside = within.all(axis=2)
            if len(run) > 1:
                inside |= self._in_run(side, run[:-1])
            self._inside[side, run] = inside
        return self._inside[side, run]

    def reach(self, run: tuple[int, ...]) -> bool:
        """Whether one of the turns may reach the last cell of ``run`` through the run."""
        if run not in self._reached:
            target = self._cells[run[-1]]
            span = (target.start, target.stop)
            side = 1.0 if span[0] > 0.0 else -1.0
            _, keep, theta = self._turns
            self._reached[run] = turns_reach(theta, keep, self._in_run(side, run), span)
        return self._reached[run]


def _reachable_through(
    cells: Sequence[Cell],
    paths: dict[int, tuple[int, ...]],
    feasible: list[bool],
    settings: RegionSettings,
    speed: float,
    accel: float,
    range_max: float,
) -> list[bool]:
    """``feasible`` with False for the openings whose fewest sub-regions leading to them no
    braking turn can follow: one must reach the last of the leading run that holds the sensor
    inside that run (beyond it, behind a corner, the run is not star-shaped)."""
    if not paths or not settings.reach_test:
        return feasible
    out, turns = list(feasible), _BrakingTurns(cells, settings, speed, accel, 1.6 * range_max)
    for i, c in enumerate(cells):
        path = paths.get(i)
        if c.kind != "opening" or not feasible[i] or path is None:
            continue
        run = tuple(itertools.takewhile(lambda k: cells[k].apex, path))
        if len(run) < 2 or cells[run[-1]].start <= 0.0 <= cells[run[-1]].stop:
            continue
        out[i] = turns.reach(run)
    return out


def _scores(cells: Sequence[Cell], goal_dir: np.ndarray) -> list[float]:
    """Per cell, the ``direction_score`` of its bisector (``Cell.bisector``) towards the goal."""
    mid = 0.5 * (np.array([c.start for c in cells]) + np.array([c.stop for c in cells]))
    return [direction_score(b, goal_dir) for b in np.column_stack([np.cos(mid), np.sin(mid)])]


def _far_widths(cells: Sequence[Cell]) -> list[float]:
    """Per cell, the length of its far side (``Cell.far_chain``, two or more vertices)."""
    if not cells:
        return []
    chains = [c.far_chain for c in cells]
    points = np.concatenate(chains)
    first = np.cumsum([len(c) for c in chains]) - [len(c) for c in chains]
    lengths = np.hypot(*np.diff(points, axis=0).T)
    inside = np.ones(len(lengths), dtype=bool)
    inside[first[1:] - 1] = False  # from one cell's chain to the next
    starts = first - np.arange(len(chains))  # the chains' first segments, with those left out
    return np.add.reduceat(lengths[inside], starts).tolist()


def _world_rings(
    safe: shapely.Geometry, fov: float, range_max: float, sensor: np.ndarray, rot: np.ndarray
) -> tuple[np.ndarray, ...]:
    """Boundary rings of the safe area inside the field of view, in world coordinates."""
    visible = shapely.intersection(safe, fov_wedge(fov, range_max))
    if visible.is_empty:
        return ()
    rings = shapely.get_rings(shapely.get_parts(visible))
    coords, ring = shapely.get_coordinates(rings, return_index=True)
    world = _to_world(coords, sensor, rot)
    world.flags.writeable = False  # the rings are read-only views of it
    return tuple(row_views(world, np.bincount(ring, minlength=len(rings)).tolist()))


def _safe(scan: Scan, settings: RegionSettings):
    """The simplified boundary and the safe area (margin applied), in the sensor frame."""
    params = scan.params
    fov, cyclic = np.deg2rad(params.fov_deg), params.full_circle
    offsets = _relative_offsets(scan)
    order = np.argsort(offsets) if cyclic else slice(None)
    distance = settings.margin + settings.simplify_tol
    boundary = free_boundary(
        offsets[order],
        scan.ranges[order],
        scan.hit[order],
        params.range,
        np.deg2rad(params.resolution_deg),
        cyclic,
        settings,
        range_offset=distance,
    )
    safe = erode(free_polygon(boundary.ring, fov, cyclic), distance, settings.mitre_limit)
    return boundary, safe


def safe_area(scan: Scan, settings: RegionSettings) -> shapely.Geometry:
    """The scan's safe area in world coordinates: what the processor partitions (the free
    space seen, simplified, eroded by the margin), without its partition."""
    if len(scan.ranges) == 0:
        return shapely.Polygon()
    sensor, rot = np.array([scan.x, scan.y]), _rotation(scan.heading)
    _, safe = _safe(scan, settings)
    return shapely.transform(safe, lambda points: _to_world(points, sensor, rot))


def process(
    scan: Scan,
    settings: RegionSettings,
    goal: Sequence[float] | None = None,
    speed: float = 20.0,
    accel: float = 0.0,
) -> SafeRegion:
    """Safe region of one scan: simplified lines, margin, sub-regions and ranked sequences.

    Paper section 2, Figs. 2-4. ``goal`` (world x, y) ranks the sequences by how well their
    opening points towards it (None: straight ahead); ``speed`` (m/s, 20 in the paper) sets the
    turning radius that decides which openings are feasible, and with the longitudinal
    acceleration ``accel`` (m/s^2) the braking turns of the reach test. A scan with no rays, or
    with no safe area, gives an empty region.
    """
    if not isinstance(scan, Scan):
        raise ValueError(f"scan: expected a Scan, got {type(scan).__name__}")
    radius = settings.turning_radius(speed)
    if not np.isfinite(accel):
        raise ValueError(f"accel: must be a finite number, got {accel}")
    sensor, rot = np.array([scan.x, scan.y]), _rotation(scan.heading)
    goal_dir = _goal_direction(goal, sensor, rot)
    if len(scan.ranges) == 0:
        return _empty(scan, settings, radius)
    params = scan.params
    fov, cyclic = np.deg2rad(params.fov_deg), params.full_circle
    boundary, safe = _safe(scan, settings)
    origin = sweep_origin(safe)
    moved = bool(np.any(origin))
    around = shapely.affinity.translate(safe, -origin[0], -origin[1]) if moved else safe
    pieces = partition(around, boundary.chords - origin, 0.0, fov, cyclic)
    cells, nb = merge_pieces(pieces, settings.merge_loss)
    cells, nb = pair_openings(cells, nb, np.deg2rad(settings.max_chord_deg))
    cells = shifted(cells, origin)
    first = _nearest(cells) if moved else _first(cells)
    openings = [i for i, c in enumerate(cells) if c.kind == "opening"]
    feasible = _feasible(cells, openings, radius)
    paths = {} if first is None else shortest_paths(nb, first)
    feasible = _reachable_through(cells, paths, feasible, settings, speed, accel, params.range)
    sequences = rank_sequences(
        paths,
        nb,
        openings,
        feasible,
        scores=_scores(cells, goal_dir),
        widths=_far_widths(cells),
        min_width=settings.min_opening_width,
        max_sequences=int(settings.max_sequences),
    )
    return SafeRegion(
        sub_regions=_sub_regions(cells, nb, feasible, sensor, rot),
        first=first,
        lines=tuple(readonly(_to_world(line, sensor, rot)) for line in boundary.lines),
        margin_lines=_world_rings(safe, fov, params.range, sensor, rot),
        sequences=sequences,
        margin=settings.margin,
        turning_radius=radius,
        sensor=scan.pose,
    )
