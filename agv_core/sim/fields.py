"""Seeded random obstacle fields: ordinary scenarios for sweeps over many fields.

A field is a straight corridor along +x: the truck starts at (0, 0) heading along it, the goal
is at (length, 0), passed along +x. Obstacles (boxes, circles and regular polygons,
rotated at random, possibly overlapping) lie wholly inside the obstacle zone
[start_free, length - goal_clear] x [-W/2, W/2]: the start-free zone before it gives
the truck room to see and react, the goal-free run-out after it room to come back to the
approach line. ``start_free`` is ``start_clear``, or, with ``stop_room``, at least the
distance to brake to rest from the start speed; ``length`` grows with it, so the obstacle zone
keeps its length and every start speed meets the same obstacles, shifted along x. The
corridor has no walls: the truck may leave it to get round an obstacle.

The layout of field ``index`` comes from ``numpy.random.default_rng((seed, index, attempt))``
alone, so it is the same whatever the number of fields, the workers or the start speed; the
start speed only sets the scenario's speed, its terminal speed bound, its time limit and,
with ``stop_room``, where along x the obstacle zone begins. A draw
that does not load as a scenario is drawn again with the next ``attempt``. The parameters are
documented in ``docs/benchmark.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from functools import cached_property

import numpy as np

from agv_core.sensing.lidar import MAX_DROPOUT, MAX_NOISE_STD, MAX_SEED, LidarParams
from agv_core.sim.limits import LIMITS
from agv_core.sim.scenario import (
    U_THRESHOLD_MARGIN,
    Goal,
    Obstacle,
    Scenario,
    ScenarioError,
    Start,
    dumps,
    parse,
)
from agv_core.vehicle.envelope import stopping_distance
from agv_core.vehicle.params import VehicleParams

GENERATOR_VERSION = 1  # raise when the same FieldSpec would draw other fields
SHAPES = ("box", "circle", "polygon")
DECIMALS = 3  # coordinates are written in mm
MAX_DRAWS = 1000  # tries to place one obstacle before the field is drawn again
MAX_ATTEMPTS = 20  # whole-field draws before giving up (a spec that cannot be met)


class FieldSpecError(ValueError):
    """A generator parameter out of range; ``name`` is the FieldSpec field."""

    def __init__(self, name: str, problem: str) -> None:
        self.name, self.problem = name, problem
        super().__init__(f"FieldSpec.{name}: {problem}")

    def __reduce__(self):  # picklable, so that it crosses from a worker process intact
        return type(self), (self.name, self.problem)


@dataclass(frozen=True)
class FieldSpec:
    """Everything that defines one random field (lengths in m, speeds in m/s).

    - ``seed``, ``index``: the field is the ``index``-th of the sweep with this ``seed``.
    - ``start_speed``: the truck's start speed; it does not change the layout.
    - ``corridor_length``, ``corridor_width``: the corridor from the start to the goal.
    - ``start_clear``, ``goal_clear``: no obstacle in the first ``start_clear`` or the last
      ``goal_clear`` metres; obstacles lie in the zone between.
    - ``stop_room``: 0 (off), or the start-free zone is at least the distance to brake from
      the start speed to rest at a_x,min (Eq. 25, ``stopping_distance``) plus ``stop_room``
      metres, so that braking straight ahead always stops before the first obstacle; the
      corridor grows by as much (``start_free``, ``length``).
    - ``density``: obstacles per 1000 m^2 of that zone (the count is rounded).
    - ``size_min``, ``size_max``: an obstacle's size is drawn uniformly in this range: each of a
      box's two sides, a circle's diameter, a regular polygon's circumscribed diameter.
    - ``shape_weights``: relative frequencies of boxes, circles and regular polygons (3 to 8
      sides, equally likely).
    - ``goal_tolerance``: the goal's reach radius (by default half the default width: a run
      succeeds when the truck comes out through the end of the corridor).
    - ``u_threshold_margin``: the planner's terminal speed bound U_threshold (Eq. 11: the speed
      at the end of every plan) is the start speed plus this (by default the margin every
      scenario without a U_threshold of its own gets, ``scenario.U_THRESHOLD_MARGIN``).
    - ``time_factor``, ``time_extra``: the time limit is time_factor x corridor_length /
      start_speed + time_extra [s].
    - ``lidar_noise_std``, ``lidar_dropout``: the LIDAR's Gaussian range noise [m] and the share
      of its rays that return nothing (``[lidar] noise_std``, ``dropout``); the noise's seed
      follows from (``seed``, ``index``), so a field sees the same scans at every start speed
      and on every rerun.
    - ``moving_share``, ``moving_speed_min``, ``moving_speed_max``: each obstacle moves with
      probability ``moving_share``, at a constant velocity (``[[obstacles]] velocity``) of a
      speed drawn uniformly in [min, max] m/s in a uniformly drawn direction. These draws come
      from a stream of their own, so the layout is the same whatever the share.
    - ``planner_overrides``: more ``[planner]`` settings of the scenario files, as (key, value)
      pairs (docs/scenarios.md), e.g. cost weights, or wall-time caps lifted so that runs do not
      depend on machine load; a ``U_threshold`` here replaces the one from the margin.
    """

    seed: int = 0
    index: int = 0
    start_speed: float = 15.0
    corridor_length: float = 170.0
    corridor_width: float = 30.0
    density: float = 2.0
    size_min: float = 2.0
    size_max: float = 8.0
    shape_weights: tuple[float, float, float] = (1.0, 1.0, 1.0)
    start_clear: float = 50.0
    goal_clear: float = 40.0
    stop_room: float = 0.0
    u_threshold_margin: float = U_THRESHOLD_MARGIN
    time_factor: float = 2.0
    time_extra: float = 10.0
    goal_tolerance: float = 15.0
    lidar_noise_std: float = 0.0
    lidar_dropout: float = 0.0
    moving_share: float = 0.0
    moving_speed_min: float = 2.0
    moving_speed_max: float = 8.0
    planner_overrides: tuple[tuple[str, float | int | bool | str], ...] = ()

    def __post_init__(self) -> None:
        _check_spec(self)

    @cached_property
    def start_free(self) -> float:
        """Where the obstacle zone begins [m]: ``start_clear``, or with ``stop_room`` at least
        the stopping distance from the start speed plus ``stop_room`` (rounded to mm)."""
        if self.stop_room == 0.0:
            return self.start_clear
        stop = stopping_distance(self.start_speed, VehicleParams().envelope) + self.stop_room
        return max(self.start_clear, round(stop, DECIMALS))

    @property
    def length(self) -> float:
        """Where the goal is [m]: ``corridor_length``, longer by what ``start_free`` adds."""
        return self.corridor_length + (self.start_free - self.start_clear)

    @property
    def zone_length(self) -> float:
        """The length of the obstacle zone, between the start-free and goal-free zones."""
        return self.corridor_length - self.start_clear - self.goal_clear

    @property
    def area(self) -> float:
        """The obstacle zone's area [m^2]."""
        return self.zone_length * self.corridor_width

    @property
    def obstacle_count(self) -> int:
        return round(self.density * self.area / 1000.0)

    @property
    def time_limit(self) -> float:
        """The scenario's ``max_time`` [s]: time_factor x length / start_speed + time_extra,
        rounded to 0.1 s, at least 1 s."""
        t = self.time_factor * self.length / self.start_speed + self.time_extra
        return max(round(t, 1), 1.0)

    @property
    def name(self) -> str:
        return f"field_s{self.seed}_{self.index:04d}_v{self.start_speed:g}"


def _check_spec(s: FieldSpec) -> None:
    for name in ("seed", "index"):
        value = getattr(s, name)
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= MAX_SEED:
            raise FieldSpecError(name, f"must be an integer in [0, {MAX_SEED}], got {value!r}")
    for f in fields(s):
        if f.name == "planner_overrides":
            continue
        value = getattr(s, f.name)
        for item in value if isinstance(value, tuple) else (value,):
            if not math.isfinite(item):
                raise FieldSpecError(f.name, f"must be finite, got {value!r}")
    positive = ("start_speed", "corridor_length", "corridor_width", "size_min", "time_factor")
    for name in (*positive, "goal_tolerance"):
        if getattr(s, name) <= 0:
            raise FieldSpecError(name, f"must be > 0, got {getattr(s, name)!r}")
    for name in ("density", "goal_clear", "stop_room", "u_threshold_margin", "time_extra"):
        if getattr(s, name) < 0:
            raise FieldSpecError(name, f"must be >= 0, got {getattr(s, name)!r}")
    for name, top in (("lidar_noise_std", MAX_NOISE_STD), ("lidar_dropout", MAX_DROPOUT)):
        if not 0.0 <= getattr(s, name) <= top:
            raise FieldSpecError(name, f"must be within [0, {top:g}], got {getattr(s, name)!r}")
    if not 0.0 <= s.moving_share <= 1.0:
        raise FieldSpecError("moving_share", f"must be within [0, 1], got {s.moving_share!r}")
    if not 0.0 <= s.moving_speed_min <= s.moving_speed_max <= LIMITS.obstacle_speed:
        raise FieldSpecError(
            "moving_speed_max",
            f"need 0 <= moving_speed_min <= moving_speed_max <= {LIMITS.obstacle_speed:g} m/s, "
            f"got {s.moving_speed_min!r} and {s.moving_speed_max!r}",
        )
    if s.size_max < s.size_min:
        raise FieldSpecError("size_max", f"must be >= size_min ({s.size_min}), got {s.size_max}")
    _check_limits(s)
    _check_room(s)
    _check_overrides(s)


def _check_limits(s: FieldSpec) -> None:
    """The bounds every scenario file has (``agv_core.sim.limits``), checked before drawing."""
    if s.start_speed > LIMITS.speed:
        raise FieldSpecError(
            "start_speed",
            f"must be <= {LIMITS.speed:g} m/s (the truck's U_max), got {s.start_speed:g}",
        )
    for name in ("corridor_length", "corridor_width"):
        if getattr(s, name) > LIMITS.coordinate:
            raise FieldSpecError(
                name, f"must be <= {LIMITS.coordinate:g} m, got {getattr(s, name):g}"
            )
    if s.stop_room > LIMITS.length:
        raise FieldSpecError("stop_room", f"must be <= {LIMITS.length:g} m, got {s.stop_room:g}")
    if s.length > LIMITS.coordinate:
        raise FieldSpecError(
            "stop_room",
            f"puts the goal {s.length:g} m out at {s.start_speed:g} m/s, beyond "
            f"{LIMITS.coordinate:g} m",
        )
    for name in ("size_max", "goal_tolerance"):
        if getattr(s, name) > LIMITS.length:
            raise FieldSpecError(name, f"must be <= {LIMITS.length:g} m, got {getattr(s, name):g}")
    if s.density * s.area / 1000.0 > LIMITS.obstacles:  # before rounding: it may be inf
        raise FieldSpecError(
            "density",
            f"gives {s.density * s.area / 1000.0:.3g} obstacles, more than a scenario holds "
            f"({LIMITS.obstacles})",
        )
    if s.time_limit > LIMITS.max_time:
        raise FieldSpecError(
            "time_factor",
            f"gives a time limit of {s.time_limit:g} s, more than {LIMITS.max_time:g} s",
        )


def _check_overrides(s: FieldSpec) -> None:
    """Validate the planner overrides as a scenario file's [planner] section would be."""
    if not s.planner_overrides:
        return
    if "mode" in dict(s.planner_overrides):
        raise FieldSpecError("planner_overrides", "mode: the sweep sets the mode of every run")
    probe = Scenario(
        "probe", Start(0.0, 0.0, 0.0, 1.0), Goal(100.0, 0.0, approach_deg=0.0, tolerance=1.0)
    )
    try:
        parse(dumps(replace(probe, planner=tuple(s.planner_overrides))), "probe")
    except (ScenarioError, TypeError, ValueError) as exc:
        problem = exc.problem if isinstance(exc, ScenarioError) else str(exc)
        where = f"{exc.where}: " if isinstance(exc, ScenarioError) and exc.where else ""
        raise FieldSpecError("planner_overrides", f"{where}{problem}") from None


def _check_room(s: FieldSpec) -> None:
    """Reject specs whose obstacles could not fit between the free zones."""
    if len(s.shape_weights) != 3 or min(s.shape_weights) < 0 or sum(s.shape_weights) <= 0:
        raise FieldSpecError(
            "shape_weights", f"need 3 weights >= 0 with a positive sum, got {s.shape_weights!r}"
        )
    if s.start_clear < 5.0:
        raise FieldSpecError("start_clear", f"must be >= 5 (the truck's body), got {s.start_clear}")
    if s.zone_length <= 0:
        raise FieldSpecError(
            "corridor_length",
            f"must exceed start_clear + goal_clear ({s.start_clear + s.goal_clear:g}), "
            f"got {s.corridor_length:g}",
        )
    if s.goal_tolerance >= s.length - s.start_free:
        raise FieldSpecError(
            "goal_tolerance", f"reaches into the start-free zone: {s.goal_tolerance:g}"
        )
    # A box of size_max sides has a diagonal of sqrt(2) size_max: it must fit in the room left.
    span = math.sqrt(2.0) * s.size_max
    room = s.zone_length
    if s.obstacle_count and span > min(s.corridor_width, room):
        raise FieldSpecError(
            "size_max",
            f"{s.size_max} m obstacles do not fit between the free zones "
            f"({s.corridor_width:g} m wide, {room:g} m long)",
        )


# ---------------------------------------------------------------------------------------------
# Drawing


def _rotated(points: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return points @ np.array([[c, s], [-s, c]])


def _draw_shape(rng: np.random.Generator, spec: FieldSpec) -> Obstacle:
    """One obstacle somewhere in the corridor (not yet checked against the free zones)."""
    weights = np.asarray(spec.shape_weights, dtype=float)
    kind = SHAPES[int(rng.choice(len(SHAPES), p=weights / weights.sum()))]
    centre = np.array(
        [
            rng.uniform(spec.start_clear, spec.corridor_length - spec.goal_clear),
            rng.uniform(-spec.corridor_width / 2, spec.corridor_width / 2),
        ]
    )
    yaw = rng.uniform(0.0, 2.0 * math.pi)
    if kind == "circle":
        radius = round(rng.uniform(spec.size_min, spec.size_max) / 2.0, DECIMALS)
        return Obstacle(center=tuple(np.round(centre, DECIMALS).tolist()), radius=radius)
    if kind == "box":
        a, b = rng.uniform(spec.size_min, spec.size_max, size=2) / 2.0
        corners = np.array([[a, b], [-a, b], [-a, -b], [a, -b]])
    else:
        sides = int(rng.integers(3, 9))
        radius = rng.uniform(spec.size_min, spec.size_max) / 2.0
        phi = np.arange(sides) * (2.0 * math.pi / sides)
        corners = radius * np.column_stack([np.cos(phi), np.sin(phi)])
    vertices = np.round(centre + _rotated(corners, yaw), DECIMALS)
    return Obstacle(vertices=tuple(map(tuple, vertices.tolist())))


def _fits(obstacle: Obstacle, spec: FieldSpec) -> bool:
    """Inside the obstacle zone: the corridor between the start-free and goal-free zones."""
    x0, y0, x1, y1 = obstacle.polygon().bounds
    half = spec.corridor_width / 2.0
    return (
        x0 >= spec.start_clear
        and x1 <= spec.corridor_length - spec.goal_clear
        and y0 >= -half
        and y1 <= half
    )


def draw_obstacles(spec: FieldSpec, attempt: int = 0) -> tuple[Obstacle, ...]:
    """The field's obstacles for one attempt; raises RuntimeError if one cannot be placed.
    They are drawn in [start_clear, corridor_length - goal_clear] and moved along x to
    where the obstacle zone begins (``start_free``), so ``stop_room`` changes no draw."""
    rng = np.random.default_rng((spec.seed, spec.index, attempt))
    obstacles = []
    for _ in range(spec.obstacle_count):
        for _draw in range(MAX_DRAWS):
            candidate = _draw_shape(rng, spec)
            if _fits(candidate, spec):
                obstacles.append(candidate)
                break
        else:
            raise RuntimeError(f"{spec.name}: could not place an obstacle in {MAX_DRAWS} draws")
    shift = spec.start_free - spec.start_clear
    return _set_moving(tuple(_shifted(o, shift) for o in obstacles), spec, attempt)


MOVING_STREAM = 1  # the velocities' generator: (seed, index, attempt, MOVING_STREAM)


def _set_moving(obstacles: tuple[Obstacle, ...], spec: FieldSpec, attempt: int):
    """Give each obstacle a velocity with probability ``moving_share``."""
    if spec.moving_share == 0.0:
        return obstacles
    rng = np.random.default_rng((spec.seed, spec.index, attempt, MOVING_STREAM))
    moved = []
    for obstacle in obstacles:
        moves, speed = rng.random() < spec.moving_share, rng.uniform(0.0, 1.0)
        heading = rng.uniform(0.0, 2.0 * math.pi)
        if moves:
            speed = spec.moving_speed_min + speed * (spec.moving_speed_max - spec.moving_speed_min)
            velocity = np.round(speed * np.array([math.cos(heading), math.sin(heading)]), DECIMALS)
            obstacle = replace(obstacle, velocity=(float(velocity[0]), float(velocity[1])))
        moved.append(obstacle)
    return tuple(moved)


def _planner(spec: FieldSpec) -> tuple[tuple[str, float | int | bool | str], ...]:
    settings = {"U_threshold": float(spec.start_speed + spec.u_threshold_margin)}
    settings.update(dict(spec.planner_overrides))
    return tuple(sorted(settings.items()))


def _lidar(spec: FieldSpec) -> LidarParams:
    """The default LIDAR, with the spec's noise seeded by the field alone."""
    if spec.lidar_noise_std == 0.0 and spec.lidar_dropout == 0.0:
        return LidarParams()
    state = np.random.SeedSequence((spec.seed, spec.index)).generate_state(1, dtype=np.uint32)
    return LidarParams(
        noise_std=spec.lidar_noise_std, dropout=spec.lidar_dropout, seed=int(state[0])
    )


def _scenario(spec: FieldSpec, obstacles: tuple[Obstacle, ...]) -> Scenario:
    return Scenario(
        name=spec.name,
        start=Start(0.0, 0.0, 0.0, float(spec.start_speed)),
        goal=Goal(float(spec.length), 0.0, approach_deg=0.0, tolerance=float(spec.goal_tolerance)),
        obstacles=obstacles,
        lidar=_lidar(spec),
        planner=_planner(spec),
        max_time=spec.time_limit,
    )


def make_field(spec: FieldSpec) -> Scenario:
    """The scenario of ``spec``: drawn again (next attempt) until it loads as a scenario file."""
    problem = ""
    for attempt in range(MAX_ATTEMPTS):
        try:
            scenario = _scenario(spec, draw_obstacles(spec, attempt))
            return parse(dumps(scenario), spec.name, spec.name)
        except (RuntimeError, ScenarioError) as exc:
            problem = str(exc)
    raise RuntimeError(f"{spec.name}: no valid field in {MAX_ATTEMPTS} attempts ({problem})")


def field_at_speeds(spec: FieldSpec, speeds: tuple[float, ...]) -> dict[float, Scenario]:
    """One field at several start speeds: the same obstacles, drawn once (with ``stop_room``
    shifted along x to where the obstacle zone begins at each speed)."""
    base = make_field(spec)
    fields_at = {}
    for v in speeds:
        at = replace(spec, start_speed=v)
        fields_at[v] = make_field_like(base, at, shift=at.start_free - spec.start_free)
    return fields_at


def make_field_like(base: Scenario, spec: FieldSpec, shift: float = 0.0) -> Scenario:
    """``spec``'s scenario with the obstacles of ``base`` moved ``shift`` metres along x
    (the same layout at another speed)."""
    scenario = _scenario(spec, tuple(_shifted(o, shift) for o in base.obstacles))
    return parse(dumps(scenario), spec.name, spec.name)


def _shifted(obstacle: Obstacle, dx: float) -> Obstacle:
    if dx == 0.0:
        return obstacle

    def moved(point: tuple[float, float]) -> tuple[float, float]:
        return (round(point[0] + dx, DECIMALS), point[1])

    if obstacle.vertices is not None:
        return replace(obstacle, vertices=tuple(moved(p) for p in obstacle.vertices))
    return replace(obstacle, center=moved(obstacle.center))


__all__ = [
    "GENERATOR_VERSION",
    "SHAPES",
    "FieldSpec",
    "FieldSpecError",
    "draw_obstacles",
    "field_at_speeds",
    "make_field",
    "make_field_like",
]
