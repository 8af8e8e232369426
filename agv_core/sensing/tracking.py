"""Moving obstacles from scans alone: pieces, tracks, velocity estimates and a predicted scan.

The planner of the paper (Liu et al., DSCC 2015, section 2) partitions one scan's free space as
if everything in it stood still. Here the hit points of each scan are cut into pieces (objects,
in the world frame: the truck knows its pose), each piece is associated with a track of the
previous scans (nearest predicted centroid within a gate), and a track's velocity is filtered
from the displacement of its centroid between scans. A track with a velocity becomes, in
``predicted_scan``, the polygon its seen points sweep over the times the truck could meet it;
every ray is shortened to that polygon, so the unchanged region pipeline (simplify, margin,
partition, sequences, OCP) keeps the plan out of where the obstacle will be. The method, its
numbers and its limits are in docs/regions.md ("Moving obstacles").
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
import shapely
from shapely.geometry import LineString, MultiPoint, Point, Polygon

from agv_core.sensing.lidar import Scan, scan

__all__ = [
    "Piece",
    "Track",
    "Tracker",
    "TrackingSettings",
    "covered",
    "earliest_arrival",
    "meeting",
    "pieces",
    "predicted_scan",
    "swept",
    "widening",
]


@dataclass(frozen=True)
class TrackingSettings:
    """Tracking and prediction parameters (lengths m, speeds m/s, times s)."""

    gap: float = 1.5  # consecutive returns farther apart than this belong to different pieces
    max_extent: float = 15.0  # a larger piece is standing structure (a wall), never tracked
    occlusion_rays: int = 3  # a nearer return within this many rays beyond an end hides it
    gate: float = 2.0  # association radius around a track's predicted centroid
    max_speed: float = 20.0  # a track without a velocity is searched within gate + this * dt
    gain: float = 0.5  # velocity filter: v += gain (measured - v)
    min_speed: float = 1.0  # slower estimates count as at rest
    min_updates: int = 1  # velocity measurements before a track counts as moving
    end_updates: int = 2  # as many in a row when the last one came from an uncut end
    max_turn_deg: float = 30.0  # the last min_updates measurements point within this of v
    outline_tol: float = 0.3  # a return this close to the outline seen before lies on it
    max_on_outline: float = 0.8  # a larger share of returns on it: the object stood
    keep: float = 1.0  # a track unseen for longer than this is dropped
    keep_moving: float = 3.0  # a moving one after this long unseen (predicted on meanwhile)
    spread: float = 1.0  # velocity uncertainty: an unseen track's sweep grows by this x time
    window: float = 8.0  # the sweep lasts at most this long after the truck's earliest arrival
    pass_length: float = 10.0  # and as long after its present-speed meeting as this takes
    slow_speed: float = 2.0  # the present speed taken is at least this
    horizon: float = 10.0  # an object the truck cannot meet within this long is not swept
    accel: float = 3.0  # the truck's acceleration bound for its earliest arrival [m/s^2]
    reach: float = 3.0  # how far ahead of the sensor the truck's margin reaches
    clearance: float = 3.0  # a sweep is cut before it comes this close to the sensor
    thickness: float = 0.5  # a sweep is widened by this (the seen face has no depth)
    keep_out_spread: float = 0.1  # a seen one's place a plan keeps out of widens this fast

    def __post_init__(self) -> None:
        names = ("gap", "max_extent", "gate", "max_speed", "window", "pass_length", "slow_speed")
        names += ("horizon",)
        for name in (*names, "accel"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"TrackingSettings.{name}: must be > 0, got {value}")
        for name in (
            "min_speed",
            "keep",
            "keep_moving",
            "spread",
            "reach",
            "clearance",
            "thickness",
            "keep_out_spread",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"TrackingSettings.{name}: must be >= 0, got {value}")
        if not 0.0 < self.max_turn_deg <= 180.0:
            raise ValueError(
                f"TrackingSettings.max_turn_deg: must be in (0, 180], got {self.max_turn_deg}"
            )
        if not 0.0 < self.gain <= 1.0:
            raise ValueError(f"TrackingSettings.gain: must be in (0, 1], got {self.gain}")
        if self.min_updates < 1 or self.end_updates < 1 or self.occlusion_rays < 0:
            raise ValueError(
                "TrackingSettings: min_updates >= 1, end_updates >= 1 and occlusion_rays >= 0"
            )

    @property
    def kept_measurements(self) -> int:
        """How many of a track's latest measurements ``Track.moving`` may look at."""
        return max(self.min_updates, self.end_updates)


@dataclass(frozen=True, eq=False)
class Piece:
    """The returns of one object in one scan (world frame).

    ``ends`` says, for the end at the lowest ray and the end at the highest, whether it is the
    object's own outline end: False where it may be cut off (by a nearer object, the edge of the
    field of view, or the range). ``whole`` is True when both are and the piece is no larger
    than ``max_extent``. A piece that is not whole has a centroid that does not follow the
    object; an uncut end does.
    """

    points: np.ndarray
    centroid: tuple[float, float]
    extent: float
    whole: bool
    ends: tuple[bool, bool] = (True, True)


@dataclass(frozen=True, eq=False)
class Track:
    """An object followed over scans; ``velocity`` is None until two whole sightings, or two
    sightings in a row that show the same end uncut."""

    id: int
    t: float  # when last seen
    centroid: tuple[float, float]
    points: np.ndarray
    velocity: tuple[float, float] | None = None
    updates: int = 0
    anchor: tuple[float, float] | None = None  # centroid of the last whole sighting
    anchor_t: float = 0.0
    anchor_sensor: tuple[float, float] = (0.0, 0.0)  # where the sensor was then
    anchor_points: np.ndarray | None = None  # and what it saw
    measured: tuple[tuple[float, float], ...] = ()  # the latest (settings.kept_measurements)
    evident: tuple[bool, ...] = ()  # whether each moved more than the view can explain
    by_end: tuple[bool, ...] = ()  # whether each came from an uncut end (not a whole sighting)
    ends: tuple[bool, bool] = (False, False)  # which ends of the last sighting were uncut
    sensor: tuple[float, float] = (0.0, 0.0)  # where the sensor was at the last sighting

    def moving(self, settings: TrackingSettings) -> bool:
        """Whether the track counts as moving: at least n measurements, a filtered speed of at
        least ``min_speed``, and each of the last n measurements evident (``_evident``) and
        within ``max_turn_deg`` of the filtered direction (the jumps of a standing object's
        centroid as the view changes are not); n is ``min_updates``, or ``end_updates`` when
        the last measurement came from an uncut end (a new face, or a face at grazing
        incidence cut into pieces, can make such an end jump once)."""
        n = settings.end_updates if self.by_end[-1:] == (True,) else settings.min_updates
        if self.velocity is None or self.updates < n or len(self.measured) < n:
            return False
        speed = math.hypot(*self.velocity)
        if speed < settings.min_speed or not all(self.evident[-n:]):
            return False
        cos_max = math.cos(math.radians(settings.max_turn_deg))
        for mx, my in self.measured[-n:]:
            m = math.hypot(mx, my)
            if m == 0.0 or (mx * self.velocity[0] + my * self.velocity[1]) / (m * speed) < cos_max:
                return False
        return True

    def predicted(self, t: float) -> np.ndarray:
        """The centroid at time ``t`` under the estimated velocity (where it is, without one)."""
        v = np.zeros(2) if self.velocity is None else np.asarray(self.velocity)
        return np.asarray(self.centroid) + v * (t - self.t)

    def at(self, t: float) -> Track:
        """The track predicted to time ``t``: its seen points and centroid moved on by the
        estimated velocity times the time since it was last seen (unchanged without one)."""
        if self.velocity is None or t == self.t:
            return self
        shift = np.asarray(self.velocity) * (t - self.t)
        c = self.predicted(t)
        return replace(self, t=t, centroid=(float(c[0]), float(c[1])), points=self.points + shift)


def _centroid(points: np.ndarray) -> tuple[float, float]:
    """The centroid of the polyline through the points (segments weighted by length), so that
    it does not depend on how densely the rays sample each part of the outline."""
    if len(points) == 1:
        return float(points[0, 0]), float(points[0, 1])
    lengths = np.hypot(*np.diff(points, axis=0).T)
    mids = 0.5 * (points[1:] + points[:-1])
    if lengths.sum() <= 0.0:
        mid = points.mean(axis=0)
    else:
        mid = (mids * lengths[:, None]).sum(axis=0) / lengths.sum()
    return float(mid[0]), float(mid[1])


def _hidden(ranges: np.ndarray, hit: np.ndarray, end: int, step: int, rays: int) -> bool:
    """Whether a nearer return lies within ``rays`` rays beyond ray ``end`` (step +-1)."""
    n = len(ranges)
    for k in range(1, rays + 1):
        j = end + step * k
        if not 0 <= j < n:
            return True  # the edge of the field of view cuts it
        if hit[j]:
            return bool(ranges[j] < ranges[end])
    return False


def pieces(sensed: Scan, settings: TrackingSettings | None = None) -> tuple[Piece, ...]:
    """The scan's returns cut into pieces where consecutive returns lie more than ``gap`` apart.

    Rays without a return between two returns do not cut (a dropped return leaves the object
    whole). An end at the edge of a field of view narrower than a full circle, within ``gap`` of
    the range, or next to a nearer return, is cut; a piece with a cut end is not whole, nor is
    one larger than ``max_extent``.
    """
    settings = settings or TrackingSettings()
    rays = np.flatnonzero(sensed.hit)
    if len(rays) == 0:
        return ()
    points = sensed.points[rays]
    jumps = np.hypot(*np.diff(points, axis=0).T) > settings.gap
    cuts = np.concatenate([[0], np.flatnonzero(jumps) + 1, [len(rays)]])
    ranges, hit = sensed.ranges, sensed.hit
    full = sensed.params.full_circle
    out = []
    for a, b in itertools.pairwise(cuts):
        xy = points[a:b]
        first, last = int(rays[a]), int(rays[b - 1])
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        extent = float(np.hypot(*(hi - lo)))
        k = settings.occlusion_rays
        beyond = sensed.params.range - settings.gap  # the object may go on out of range
        ends = (
            not ((not full and first == 0) or ranges[first] > beyond
                 or _hidden(ranges, hit, first, -1, k)),
            not ((not full and last == len(ranges) - 1) or ranges[last] > beyond
                 or _hidden(ranges, hit, last, +1, k)),
        )  # fmt: skip
        whole = all(ends) and extent <= settings.max_extent
        out.append(Piece(xy.copy(), _centroid(xy), extent, whole, ends))
    return tuple(out)


def _associate(
    tracks: Sequence[Track], found: Sequence[Piece], t: float, settings: TrackingSettings
) -> dict[int, int]:
    """Greedy one-to-one pairs (track index -> piece index), nearest first, within the gates."""
    pairs = []
    for i, track in enumerate(tracks):
        dt = t - track.t
        gate = settings.gate + (settings.max_speed * dt if track.velocity is None else 0.0)
        at = track.predicted(t)
        for j, piece in enumerate(found):
            d = float(np.hypot(*(np.asarray(piece.centroid) - at)))
            if d <= gate:
                pairs.append((d, i, j))
    matched: dict[int, int] = {}
    used: set[int] = set()
    for _, i, j in sorted(pairs):
        if i not in matched and j not in used:
            matched[i] = j
            used.add(j)
    return matched


def _view_shift(piece: Piece, before: tuple[float, float], sensed: Scan) -> float:
    """How far the centroid of a standing object's seen outline may shift between a sighting
    from ``before`` and this one [m]: its extent times the angle the view of it turned through,
    plus one ray spacing at its distance (where the ends of the outline fall) and twice the
    range noise."""
    cx, cy = piece.centroid
    a = math.atan2(cy - before[1], cx - before[0])
    b = math.atan2(cy - sensed.y, cx - sensed.x)
    turn = abs(math.remainder(b - a, 2.0 * math.pi))
    spacing = math.hypot(cx - sensed.x, cy - sensed.y) * math.radians(sensed.params.resolution_deg)
    return piece.extent * turn + 2.0 * spacing + 2.0 * sensed.params.noise_std


def _on_outline(points: np.ndarray, before: np.ndarray, tol: float) -> float:
    """The share of ``points`` within ``tol`` of the polyline through ``before``."""
    outline = LineString(before) if len(before) > 1 else Point(before[0])
    return float(np.mean(shapely.distance(shapely.points(points), outline) <= tol))


END_RETURNS = 3  # returns a piece needs before its uncut end measures motion


@dataclass(frozen=True)
class _Measurement:
    """A displacement of the object between two sightings ``dt`` apart, with the sensor's
    place and the returns of the earlier one (what ``_evident`` compares with)."""

    shift: tuple[float, float]
    dt: float
    sensor_before: tuple[float, float]
    points_before: np.ndarray
    by_end: bool  # of an uncut end, not of the centroid between whole sightings


def _evident(m: _Measurement, piece: Piece, sensed: Scan, s: TrackingSettings) -> bool:
    """Whether a displacement shows motion: larger than ``_view_shift``, with fewer than
    ``max_on_outline`` of the returns on the outline seen before, and fewer than that of the
    returns seen before on the outline seen now (a standing object's faces seen both times lie
    where they lay, whatever its centroid or its seen ends did, also when a face appears or
    disappears)."""
    if math.hypot(*m.shift) <= _view_shift(piece, m.sensor_before, sensed):
        return False
    tol = s.outline_tol + 2.0 * sensed.params.noise_std
    on = max(_on_outline(piece.points, m.points_before, tol),
             _on_outline(m.points_before, piece.points, tol))  # fmt: skip
    return on < s.max_on_outline


def _measurement(track: Track, piece: Piece, t: float) -> _Measurement | None:
    """The object's displacement since an earlier sighting: of the centroid since the last
    whole sighting when this one is whole too, else of an end that this sighting and the one
    before both show uncut (the end at the lowest ray first); None without either."""
    if piece.whole and track.anchor is not None and t > track.anchor_t:
        shift = (piece.centroid[0] - track.anchor[0], piece.centroid[1] - track.anchor[1])
        dt = t - track.anchor_t
        return _Measurement(shift, dt, track.anchor_sensor, track.anchor_points, by_end=False)
    if t <= track.t:
        return None
    if min(len(piece.points), len(track.points)) < END_RETURNS:
        return None  # a short piece's uncut end lies where the cut one does
    for side, end in ((0, 0), (1, -1)):
        if piece.ends[side] and track.ends[side]:
            now, before = piece.points[end], track.points[end]
            shift = (float(now[0] - before[0]), float(now[1] - before[1]))
            return _Measurement(shift, t - track.t, track.sensor, track.points, by_end=True)
    return None


def _updated(
    track: Track, piece: Piece, t: float, sensed: Scan, settings: TrackingSettings
) -> Track:
    """``track`` seen again as ``piece`` at time t in ``sensed``: a displacement
    (``_measurement``) over the time it took is a velocity measurement, evident if it exceeds
    what the view can explain (``_evident``); a whole sighting becomes the next anchor."""
    here = (sensed.x, sensed.y)
    seen = replace(
        track, t=t, centroid=piece.centroid, points=piece.points, ends=piece.ends, sensor=here
    )
    if piece.whole:
        seen = replace(
            seen, anchor=piece.centroid, anchor_t=t, anchor_sensor=here, anchor_points=piece.points
        )
    found = _measurement(track, piece, t)
    if found is None:
        return seen
    m = (found.shift[0] / found.dt, found.shift[1] / found.dt)
    evident = _evident(found, piece, sensed, settings)
    if track.velocity is None:
        v = m
    else:
        vx, vy = track.velocity
        v = (vx + settings.gain * (m[0] - vx), vy + settings.gain * (m[1] - vy))
    return replace(
        seen,
        velocity=v,
        updates=track.updates + 1,
        measured=(*track.measured, m)[-settings.kept_measurements :],
        evident=(*track.evident, evident)[-settings.kept_measurements :],
        by_end=(*track.by_end, found.by_end)[-settings.kept_measurements :],
    )


class Tracker:
    """Follows the pieces of successive scans; ``update`` returns the tracks seen in a scan.

    Deterministic: the same scans at the same times give the same tracks and ids.
    """

    def __init__(self, settings: TrackingSettings | None = None) -> None:
        self.settings = settings or TrackingSettings()
        self.reset()

    def reset(self) -> None:
        self.tracks: tuple[Track, ...] = ()
        self._next_id = 0

    def update(self, sensed: Scan, t: float) -> tuple[Track, ...]:
        """Fold in the scan taken at time ``t``; pieces larger than ``max_extent`` are not
        followed. Returns the tracks seen in this scan; ``tracks`` also keeps those unseen
        for up to ``keep`` (``keep_moving`` if moving: out of view, hidden, or missed)."""
        s = self.settings
        found = [p for p in pieces(sensed, s) if p.extent <= s.max_extent]
        matched = _associate(self.tracks, found, t, s)
        seen, kept = [], []
        for i, track in enumerate(self.tracks):
            if i in matched:
                seen.append(_updated(track, found[matched[i]], t, sensed, s))
            elif t - track.t <= (s.keep_moving if track.moving(s) else s.keep):
                kept.append(track)
        claimed = set(matched.values())
        for j, piece in enumerate(found):
            if j not in claimed:
                here = (sensed.x, sensed.y)
                anchor = piece.centroid if piece.whole else None
                seen.append(Track(self._next_id, t, piece.centroid, piece.points, anchor=anchor,
                                  anchor_t=t, anchor_sensor=here,
                                  anchor_points=piece.points if piece.whole else None,
                                  ends=piece.ends, sensor=here))  # fmt: skip
                self._next_id += 1
        self.tracks = tuple(seen + kept)
        return tuple(seen)


# ---------------------------------------------------------------------------------------------
# Prediction


def earliest_arrival(distance: float, speed: float, accel: float, top: float) -> float:
    """The least time [s] for a truck at ``speed`` to cover ``distance`` accelerating at
    ``accel`` up to ``top`` (distance = U t + a t^2 / 2 until U reaches top, then U t)."""
    if distance <= 0.0:
        return 0.0
    speed = min(max(speed, 0.0), top)
    t_top = (top - speed) / accel
    d_top = speed * t_top + 0.5 * accel * t_top**2
    if distance >= d_top:
        return t_top + (distance - d_top) / top
    return (-speed + math.sqrt(speed**2 + 2.0 * accel * distance)) / accel


def swept(points: np.ndarray, velocity: Sequence[float], t0: float, t1: float, width: float):
    """The region the seen points' convex hull covers while translated by v t, t in [t0, t1],
    widened by ``width`` (the hull of the hull at t0 and at t1: the sweep of a convex set)."""
    v = np.asarray(velocity, dtype=float)
    hull = MultiPoint(np.vstack([points + v * t0, points + v * t1])).convex_hull
    return hull.buffer(width, quad_segs=2)


def covered(t: float, speed: float, accel: float, top: float) -> float:
    """The distance [m] a truck at ``speed`` covers in ``t`` s accelerating at ``accel`` up to
    ``top`` (the inverse of ``earliest_arrival``)."""
    speed = min(max(speed, 0.0), top)
    t_top = (top - speed) / accel
    if t > t_top:
        return speed * t_top + 0.5 * accel * t_top**2 + top * (t - t_top)
    return speed * t + 0.5 * accel * t**2


def meeting(
    points: np.ndarray,
    velocity: Sequence[float],
    sensor: Point,
    reach: float,
    cover: Callable[[float], float],
    horizon: float,
) -> float | None:
    """The first time in [0, horizon] at which the truck, covering ``cover(t)`` metres by time
    t, can be within ``reach`` of the moving points; None if it cannot within the horizon.
    Sampled every 0.1 s, then refined by bisection to 1 ms."""
    v = np.asarray(velocity, dtype=float)

    def apart(t: float) -> float:
        return float(shapely.distance(MultiPoint(points + v * t), sensor)) - reach - cover(t)

    times = np.linspace(0.0, horizon, max(2, round(horizon / 0.1) + 1))
    moved = points[None, :, :] + times[:, None, None] * v
    gaps = shapely.distance(shapely.multipoints(moved), sensor) - reach
    met = np.flatnonzero(gaps <= np.array([cover(t) for t in times]))
    if len(met) == 0:
        return None
    if met[0] == 0:
        return 0.0
    lo, hi = float(times[met[0] - 1]), float(times[met[0]])
    while hi - lo > 1e-3:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if apart(mid) <= 0.0 else (mid, hi)
    return hi


def _sweep_for(
    track: Track, sensor: Point, speed: float, top: float, settings: TrackingSettings
) -> Polygon | None:
    """The sweep of one moving track over [t0, t1], cut short before it comes within
    ``clearance`` of the sensor; None if the truck cannot meet the object within ``horizon``
    or the object is that close already.

    t0 is the earliest time the truck, accelerating, can be within ``reach`` of the object
    where the object is then (``meeting``); t1 is the time it would be, holding its present
    speed (at least ``slow_speed``), plus the time that speed takes over ``pass_length`` (the
    truck's length, the object's depth and the margins), at most ``window`` after t0.
    """
    s = settings
    points, v = track.points, track.velocity
    t0 = meeting(points, v, sensor, s.reach, lambda t: covered(t, speed, s.accel, top), s.horizon)
    if t0 is None:
        return None
    slow = max(speed, s.slow_speed)
    t_late = meeting(points, v, sensor, s.reach, lambda t: slow * t, s.horizon)
    t_late = s.horizon if t_late is None else t_late
    t1 = min(t0 + s.window, max(t0, t_late) + s.pass_length / slow)

    def near(t_end: float) -> bool:
        shape = swept(points, v, t0, t_end, s.thickness)
        return float(shapely.distance(shape, sensor)) < s.clearance

    if near(t0):
        return None
    if near(t1):
        lo, hi = t0, t1
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if near(mid) else (mid, hi)
        t1 = lo
    return swept(points, v, t0, t1, s.thickness)


def widening(track: Track, t: float, settings: TrackingSettings) -> float:
    """How much the track's predicted place at time ``t`` is widened [m]: ``thickness``, and
    for one unseen since ``track.t``, ``spread`` times that time (its velocity estimate's error
    grows into a position error)."""
    return settings.thickness + settings.spread * max(t - track.t, 0.0)


def _sweep_now(
    track: Track, t: float, sensor: Point, speed: float, top: float, settings: TrackingSettings
) -> Polygon | None:
    """``_sweep_for`` of the track predicted to time ``t`` (``Track.at``), widened by
    ``widening``."""
    grown = replace(settings, thickness=widening(track, t, settings))
    return _sweep_for(track.at(t), sensor, speed, top, grown)


def predicted_scan(
    sensed: Scan,
    tracks: Sequence[Track],
    speed: float,
    top: float,
    settings: TrackingSettings | None = None,
    t: float | None = None,
) -> Scan:
    """The scan with each ray shortened to the sweep of every moving track (``_sweep_now``):
    the scan the region processor would see if each moving object were a standing one covering
    the places it may be when the truck, at ``speed`` [m/s] and at most ``top``, gets there.
    ``t`` is the scan's time: tracks last seen earlier are predicted to it (None: each where it
    was last seen)."""
    settings = settings or TrackingSettings()
    sensor = Point(sensed.x, sensed.y)
    sweeps = [
        shape
        for track in tracks
        if track.moving(settings)
        and (shape := _sweep_now(track, track.t if t is None else t, sensor, speed, top, settings))
        is not None
    ]
    if not sweeps:
        return sensed
    clean = replace(sensed.params, noise_std=0.0, dropout=0.0)
    virtual = scan(sensed.pose, sweeps, clean)
    shorter = virtual.hit & (virtual.ranges < sensed.ranges)
    ranges = np.where(shorter, virtual.ranges, sensed.ranges)
    return replace(sensed, ranges=ranges, hit=sensed.hit | virtual.hit)
