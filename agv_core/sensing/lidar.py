"""Planar LIDAR at the truck's front centre (paper section 2, Fig. 2).

Each ray returns the distance to the closest obstacle boundary, or "no hit" at the full range
R_LIDAR. The cast is vectorised without a loop over rays: every edge within range is paired with the
rays inside its angular span (a sparse rays x edges broadcast), and each ray keeps its nearest hit.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from shapely.geometry import Polygon

from agv_core.sensing.obstacles import obstacle_edges

__all__ = ["Lidar", "LidarParams", "ObstacleSet", "Scan", "scan", "validate_pose"]


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.flags.writeable = False
    return a


MAX_NOISE_STD = 5.0  # m
MAX_DROPOUT = 0.9
MAX_SEED = 2**32 - 1
# a range shorter than the truck's body (4.6 m) sees nothing it could plan around, and a finer
# resolution than this gives more rays than any scenario may have (docs/scenarios.md)
MIN_RANGE = 5.0  # m
MIN_RESOLUTION_DEG = 0.01


def _require_within(
    params: LidarParams,
    name: str,
    low: float,
    high: float,
    *,
    open_low: bool = False,
    unit: str = "",
) -> None:
    """``params.name`` finite and in [low, high], or (low, high] with ``open_low``."""
    value = getattr(params, name)
    above = value > low if open_low else value >= low
    if not (np.isfinite(value) and above and value <= high):
        span = f"{'(' if open_low else '['}{low:g}, {high:g}]{unit}"
        raise ValueError(f"LidarParams.{name}: must be in {span}, got {value}")


@dataclass(frozen=True)
class LidarParams:
    """R_LIDAR (m), angular resolution ε (deg) and field of view (deg, centred on the heading).

    A noisy sensor: each return's range gets Gaussian noise of standard deviation ``noise_std``
    (m), and each ray that hits returns nothing with probability ``dropout``; scan ``index`` of
    a run draws from the generator seeded by (``seed``, index), so the same seed gives the same
    scans in any order.
    """

    range: float = 100.0
    resolution_deg: float = 0.5
    fov_deg: float = 180.0
    noise_std: float = 0.0
    dropout: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        if not np.isfinite(self.range) or self.range < MIN_RANGE:
            raise ValueError(
                f"LidarParams.range: must be at least {MIN_RANGE:g} m, got {self.range}"
            )
        _require_within(self, "resolution_deg", MIN_RESOLUTION_DEG, 45.0)
        _require_within(self, "fov_deg", 0.0, 360.0, open_low=True)
        _require_within(self, "noise_std", 0.0, MAX_NOISE_STD, unit=" m")
        _require_within(self, "dropout", 0.0, MAX_DROPOUT)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise ValueError(f"LidarParams.seed: must be a whole number, got {self.seed!r}")
        if not 0 <= self.seed <= MAX_SEED:
            raise ValueError(f"LidarParams.seed: must be in [0, {MAX_SEED}], got {self.seed}")

    @property
    def noisy(self) -> bool:
        return self.noise_std > 0.0 or self.dropout > 0.0

    @property
    def full_circle(self) -> bool:
        return self.fov_deg >= 360.0 - 1e-9

    @property
    def n_rays(self) -> int:
        """361 for the defaults: both ends of the 180 deg field of view are rays."""
        steps = max(1, round(self.fov_deg / self.resolution_deg))
        return steps if self.full_circle else steps + 1

    @property
    def offsets(self) -> np.ndarray:
        """Ray directions relative to the heading (rad), increasing (counter-clockwise)."""
        half = np.deg2rad(self.fov_deg) / 2.0
        if self.full_circle:
            return np.linspace(-np.pi, np.pi, self.n_rays, endpoint=False)
        return np.linspace(-half, half, self.n_rays)


def validate_pose(pose: Sequence[float]) -> tuple[float, float, float]:
    """Return ``pose`` as (x, y, heading) floats, or raise ValueError for a bad or NaN pose."""
    try:
        arr = np.asarray(pose, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ValueError("pose: expected (x, y, heading) numbers") from exc
    if arr.shape != (3,):
        raise ValueError(f"pose: expected (x, y, heading), got {len(arr)} values")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"pose: contains NaN or infinite values {tuple(arr)}")
    return float(arr[0]), float(arr[1]), float(arr[2])


@dataclass(frozen=True)
class Scan:
    """One LIDAR sweep: sensor pose (front centre), world ray angles, ranges and hit mask.

    ``ranges[i] == params.range`` and ``hit[i] is False`` for a ray that saw nothing.
    Arrays are read-only. A scan with no rays is valid (the empty scan).
    """

    x: float
    y: float
    heading: float
    angles: np.ndarray
    ranges: np.ndarray
    hit: np.ndarray
    params: LidarParams = field(default_factory=LidarParams)

    def __post_init__(self) -> None:
        validate_pose((self.x, self.y, self.heading))
        angles = np.asarray(self.angles, dtype=float)
        ranges = np.asarray(self.ranges, dtype=float)
        hit = np.asarray(self.hit, dtype=bool)
        if angles.ndim != 1 or ranges.shape != angles.shape or hit.shape != angles.shape:
            raise ValueError(
                "Scan: angles, ranges and hit must be 1-D arrays of one length, got "
                f"{angles.shape}, {ranges.shape}, {hit.shape}"
            )
        if not np.all(np.isfinite(angles)):
            raise ValueError("Scan.angles: contains NaN or infinite values")
        if np.any(np.isnan(ranges)):
            raise ValueError(f"Scan.ranges: {int(np.isnan(ranges).sum())} NaN range(s)")
        if np.any(ranges < 0.0) or np.any(ranges > self.params.range * (1 + 1e-12)):
            raise ValueError(f"Scan.ranges: must lie in [0, {self.params.range}]")
        if np.any(~hit & (ranges < self.params.range * (1 - 1e-12))):
            raise ValueError("Scan.hit: a ray without a hit must have the full range")
        object.__setattr__(self, "x", float(self.x))
        object.__setattr__(self, "y", float(self.y))
        object.__setattr__(self, "heading", float(self.heading))
        object.__setattr__(self, "angles", _readonly(angles))
        object.__setattr__(self, "ranges", _readonly(ranges))
        object.__setattr__(self, "hit", _readonly(hit))

    @property
    def pose(self) -> tuple[float, float, float]:
        return self.x, self.y, self.heading

    @property
    def points(self) -> np.ndarray:
        """World coordinates of every ray's end point (the return, or the range)."""
        return np.column_stack(
            [self.x + self.ranges * np.cos(self.angles), self.y + self.ranges * np.sin(self.angles)]
        )


@dataclass(frozen=True)
class ObstacleSet:
    """Obstacle polygons with their boundary edges precomputed for fast repeated scans."""

    polygons: tuple[Polygon, ...]
    edges: np.ndarray

    @classmethod
    def from_polygons(cls, polygons: Sequence[Polygon]) -> ObstacleSet:
        polys = tuple(polygons)
        return cls(polys, _readonly(obstacle_edges(polys)))


def _candidate_edges(edges: np.ndarray, sensor: np.ndarray, r_max: float) -> np.ndarray:
    """Edges that come within the range, oriented counter-clockwise as seen from the sensor.

    Edges collinear with the sensor are dropped: a ray meets them only at an end point, which is
    also an end point of a neighbouring edge.
    """
    p0, p1 = edges[:, :2] - sensor, edges[:, 2:] - sensor
    d = p1 - p0
    dd = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
    lam = np.clip(-np.einsum("ij,ij->i", p0, d) / dd, 0.0, 1.0)
    nearest = p0 + lam[:, None] * d
    cross = p0[:, 0] * p1[:, 1] - p0[:, 1] * p1[:, 0]
    keep = (np.einsum("ij,ij->i", nearest, nearest) <= r_max**2) & (np.abs(cross) > 1e-12)
    flip = cross < 0.0
    out = np.where(flip[:, None], np.hstack([p1, p0]), np.hstack([p0, p1]))
    return out[keep]


def _ray_windows(
    edges: np.ndarray, heading: float, params: LidarParams
) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (edge, ray) whose ray direction lies in the edge's angular span seen from the sensor.

    Each edge spans less than 180 deg counter-clockwise from its first end point; the span is cut
    to ray indices (with a one-ray slack, settled exactly by the intersection test), once as is and
    once shifted by a full turn so that spans crossing the back of the sensor are found too.
    """
    n = params.n_rays
    step = np.deg2rad(params.fov_deg) / (n if params.full_circle else max(n - 1, 1))
    first = params.offsets[0]
    a0 = np.arctan2(edges[:, 1], edges[:, 0]) - heading
    span = np.arctan2(
        edges[:, 0] * edges[:, 3] - edges[:, 1] * edges[:, 2],
        edges[:, 0] * edges[:, 2] + edges[:, 1] * edges[:, 3],
    )
    a0 = first + np.mod(a0 - first, 2.0 * np.pi)
    lo = np.concatenate([a0, a0 - 2.0 * np.pi])
    hi = lo + np.concatenate([span, span])
    k_lo = np.maximum(np.floor((lo - first) / step).astype(int), 0)
    k_hi = np.minimum(np.ceil((hi - first) / step).astype(int), n - 1)
    counts = np.maximum(k_hi - k_lo + 1, 0)
    edge_of_pair = np.repeat(np.tile(np.arange(len(edges)), 2), counts)
    start = np.repeat(k_lo - np.cumsum(counts) + counts, counts)
    ray_of_pair = start + np.arange(counts.sum())
    if params.full_circle:
        ray_of_pair %= n
    return edge_of_pair, ray_of_pair


def _cast(edges: np.ndarray, angles: np.ndarray, heading: float, params: LidarParams) -> np.ndarray:
    """First-hit distance of each ray over the (edge, ray) pairs; the range where none is hit.

    Edges are relative to the sensor and counter-clockwise, so a ray s + t u meets edge
    p + lam d (lam in [0, 1]) with den = u x d > 0, t = (p x d)/den and lam = (p x u)/den.
    """
    ranges = np.full(len(angles), params.range)
    if len(edges) == 0 or len(angles) == 0:
        return ranges
    e, k = _ray_windows(edges, heading, params)
    px, py = edges[e, 0], edges[e, 1]
    dx, dy = edges[e, 2] - px, edges[e, 3] - py
    ux, uy = np.cos(angles[k]), np.sin(angles[k])
    den = ux * dy - uy * dx
    lam_num = px * uy - py * ux
    slack = 1e-9 * den  # a ray through a vertex hits both edges that meet there
    ok = (den > 0.0) & (lam_num >= -slack) & (lam_num <= den + slack)
    t = (px[ok] * dy[ok] - py[ok] * dx[ok]) / den[ok]
    np.minimum.at(ranges, k[ok], t)
    return ranges


def _corrupt(
    ranges: np.ndarray, hit: np.ndarray, params: LidarParams, index: int
) -> tuple[np.ndarray, np.ndarray]:
    """Range noise on the returns and dropped returns, drawn for every ray (hit or not) so that
    the draws of one ray do not depend on what the others see."""
    rng = np.random.default_rng([params.seed, index])
    noise = rng.normal(0.0, 1.0, len(ranges)) * params.noise_std
    dropped = rng.random(len(ranges)) < params.dropout
    noisy = np.where(hit, np.clip(ranges + noise, 0.0, params.range), ranges)
    hit = hit & ~dropped
    return np.where(hit, noisy, params.range), hit


def scan(
    pose: Sequence[float],
    obstacles: Sequence[Polygon] | ObstacleSet,
    params: LidarParams | None = None,
    index: int = 0,
) -> Scan:
    """Scan the obstacles from ``pose`` = (x, y, heading) of the truck's front centre; ``index``
    (the scan's number in a run) picks the noise of a noisy sensor."""
    params = params or LidarParams()
    x, y, heading = validate_pose(pose)
    if not isinstance(obstacles, ObstacleSet):
        obstacles = ObstacleSet.from_polygons(obstacles)
    sensor = np.array([x, y])
    angles = heading + params.offsets
    edges = _candidate_edges(obstacles.edges, sensor, params.range)
    ranges = _cast(edges, angles, heading, params)
    hit = ranges < params.range
    if params.noisy:
        ranges, hit = _corrupt(ranges, hit, params, index)
    return Scan(x, y, heading, angles, ranges, hit, params)


@dataclass(frozen=True)
class Lidar:
    """A LIDAR with fixed parameters: ``Lidar().scan(pose, obstacles)``."""

    params: LidarParams = field(default_factory=LidarParams)

    def scan(
        self, pose: Sequence[float], obstacles: Sequence[Polygon] | ObstacleSet, index: int = 0
    ) -> Scan:
        return scan(pose, obstacles, self.params, index)
