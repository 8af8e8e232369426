"""Scenario files: the field, the start, the goal and the settings of one run (TOML).

The format is documented in ``docs/scenarios.md``. Loading validates everything and raises
``ScenarioError`` naming the file and the field; ``dumps`` writes a file that loads back to an
equal scenario.
"""

from __future__ import annotations

import math
import stat
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import tomli_w
from shapely.geometry import Polygon

from agv_core.codegen import CODEGEN_MODES
from agv_core.planning.budget import BUDGETS
from agv_core.planning.footprint import FOOTPRINTS
from agv_core.planning.plan import Goal
from agv_core.planning.settings import SOLVERS, PlannerSettings, Weights
from agv_core.regions.settings import RegionSettings
from agv_core.sensing.lidar import MAX_DROPOUT, MAX_NOISE_STD, MAX_SEED, LidarParams
from agv_core.sensing.obstacles import circle, polygon
from agv_core.sim.limits import INTEGER_LIMITS, LIMITS, TIME_LIMITS
from agv_core.sim.truck import vehicle_region_settings
from agv_core.sim.world import World, footprint
from agv_core.vehicle.params import VehicleParams
from agv_core.vehicle.planning_model import LOW_SPEED_MODELS

CIRCLE_SIDES = 32
U_THRESHOLD_MARGIN = 1.0  # [m/s]: U_threshold = start speed + this, unless [planner] sets it
PLANNER_KEYS = {f.name for f in fields(PlannerSettings)} - {
    "weights",
    "ipopt",
    "ipopt_warm",
    "R_lidar",
}
WEIGHT_KEYS = {f.name for f in fields(Weights)}
REGION_KEYS = {
    "margin_buffer",
    "simplify_tol",
    "jump_threshold",
    "jump_factor",
    "max_chord_deg",
    "mitre_limit",
    "max_sequences",
}
OVERRIDE_KEYS = PLANNER_KEYS | WEIGHT_KEYS | REGION_KEYS


class ScenarioError(ValueError):
    """A scenario file that cannot be used; the message names the file and the field."""

    def __init__(self, source: str, where: str, problem: str) -> None:
        self.source, self.where, self.problem = source, where, problem
        super().__init__(f"{source}: {where}: {problem}" if where else f"{source}: {problem}")

    def __reduce__(self):  # picklable, so that it crosses from a worker process intact
        return type(self), (self.source, self.where, self.problem)


@dataclass(frozen=True)
class Start:
    """The truck's front axle centre (the planning point), heading and speed."""

    x: float
    y: float
    heading_deg: float
    speed: float

    @property
    def psi(self) -> float:
        return math.radians(self.heading_deg)


@dataclass(frozen=True)
class Obstacle:
    """A polygon (vertices) or a circle (center, radius), kept as written for round trips, and
    its constant velocity [m/s, world frame] from t = 0 (at rest by default)."""

    vertices: tuple[tuple[float, float], ...] | None = None
    center: tuple[float, float] | None = None
    radius: float | None = None
    velocity: tuple[float, float] = (0.0, 0.0)

    @property
    def moving(self) -> bool:
        return self.velocity != (0.0, 0.0)

    def polygon(self) -> Polygon:
        """The obstacle's validated polygon (built once)."""
        return self._shape

    @cached_property
    def _shape(self) -> Polygon:
        if self.vertices is not None:
            return polygon(self.vertices)
        return circle(self.center, self.radius, n=CIRCLE_SIDES)

    def to_toml(self) -> dict[str, Any]:
        if self.vertices is not None:
            table: dict[str, Any] = {"polygon": [list(v) for v in self.vertices]}
        else:
            table = {"circle": {"center": list(self.center), "radius": self.radius}}
        if self.moving:
            table["velocity"] = list(self.velocity)
        return table


@dataclass(frozen=True)
class Scenario:
    name: str
    start: Start
    goal: Goal
    obstacles: tuple[Obstacle, ...] = ()
    lidar: LidarParams = field(default_factory=LidarParams)
    planner: tuple[tuple[str, Any], ...] = ()
    max_time: float = 60.0

    def world(self) -> World:
        velocities = tuple(o.velocity for o in self.obstacles)
        return World(
            tuple(o.polygon() for o in self.obstacles),
            velocities if any(o.moving for o in self.obstacles) else (),
        )

    def planner_settings(self, base: PlannerSettings | None = None) -> PlannerSettings:
        """The planner's settings with this scenario's overrides and its LIDAR range.

        Without a ``U_threshold`` of its own the terminal speed bound (Eq. 11) is the start
        speed plus ``U_THRESHOLD_MARGIN``: the plans may end a little faster than the truck
        starts, never slower than it by a default.
        """
        base = base or PlannerSettings()
        overrides = dict(self.planner)
        weights = {k: v for k, v in overrides.items() if k in WEIGHT_KEYS}
        top = {k: v for k, v in overrides.items() if k in PLANNER_KEYS}
        top.setdefault("U_threshold", self.start.speed + U_THRESHOLD_MARGIN)
        return replace(
            base, R_lidar=self.lidar.range, weights=replace(base.weights, **weights), **top
        )

    def with_planner(self, **overrides: Any) -> Scenario:
        """This scenario with these ``[planner]`` settings added or replaced."""
        merged = {**dict(self.planner), **overrides}
        return replace(self, planner=tuple(sorted(merged.items())))

    def start_blockers(self) -> tuple[int, ...]:
        """Indices of the obstacles that touch the truck's body at the start."""
        s = self.start
        return self.world().colliding(footprint(s.x, s.y, s.psi, VehicleParams()))

    def region_settings(self, base: RegionSettings | None = None) -> RegionSettings:
        """The processor's settings with this scenario's overrides: on ``base``, by default
        those of the ``VehicleParams()`` truck (``agv_core.sim.truck``)."""
        base = base or vehicle_region_settings(VehicleParams())
        return replace(base, **{k: v for k, v in self.planner if k in REGION_KEYS})


# ---------------------------------------------------------------------------------------------
# Reading


class _Reader:
    """Typed access to one TOML table, raising ScenarioError with the field's dotted path."""

    def __init__(self, source: str, table: Mapping[str, Any], path: str) -> None:
        self.source, self.table, self.path = source, table, path

    def where(self, key: str) -> str:
        key = key if key.isidentifier() and len(key) <= 40 else _short(key)
        return f"{self.path}.{key}" if self.path else key

    def fail(self, key: str, problem: str) -> ScenarioError:
        return ScenarioError(self.source, self.where(key), problem)

    def allow(self, keys: set[str]) -> None:
        for key in self.table:
            if key not in keys:
                raise self.fail(key, f"unknown key (allowed: {', '.join(sorted(keys))})")

    def number(
        self,
        key: str,
        default: float | None = None,
        *,
        bound: float,
        positive: bool = False,
        non_negative: bool = False,
    ) -> float:
        if key not in self.table:
            if default is None:
                raise self.fail(key, "missing")
            return default
        return _number(self.table[key], self.fail, key, bound, positive, non_negative)

    def string(self, key: str, default: str) -> str:
        value = self.table.get(key, default)
        if not isinstance(value, str) or not value:
            raise self.fail(key, f"must be a non-empty string, got {value!r}")
        if len(value) > LIMITS.name_chars:
            raise self.fail(key, f"longer than {LIMITS.name_chars} characters ({len(value)})")
        if not value.isprintable():  # a newline or a terminal escape in every message naming it
            raise self.fail(key, f"must hold printable characters only, got {value!r}")
        return value

    def sub(self, key: str, *, required: bool) -> _Reader | None:
        if key not in self.table:
            if required:
                raise self.fail(key, "missing section")
            return None
        value = self.table[key]
        if not isinstance(value, Mapping):
            raise self.fail(key, f"must be a table, got {type(value).__name__}")
        return _Reader(self.source, value, self.where(key))


def _number(
    value: Any,
    fail,
    key: str,
    bound: float,
    positive: bool = False,
    non_negative: bool = False,
) -> float:
    """A finite number with ``|value| <= bound`` (an int is compared before it becomes a float)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise fail(key, f"must be a number, got {type(value).__name__} {_short(value)}")
    if isinstance(value, float) and not math.isfinite(value):
        raise fail(key, f"must be finite, got {value}")
    if not -bound <= value <= bound:
        raise fail(key, f"must be within +-{bound:g}, got {_short(value)}")
    value = float(value)
    if positive and value <= 0:
        raise fail(key, f"must be > 0, got {value}")
    if non_negative and value < 0:
        raise fail(key, f"must be >= 0, got {value}")
    return value


def _short(value: Any) -> str:
    """``repr(value)``, cut to a length an error line can carry."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**15:
        return f"an integer of {len(str(abs(value)))} digits"
    text = repr(value)
    return text if len(text) <= 60 else f"{text[:57]}..."


def _point(value: Any, fail, key: str) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise fail(key, f"must be a pair [x, y], got {_short(value)}")
    bound = LIMITS.coordinate
    return (_number(value[0], fail, key, bound), _number(value[1], fail, key, bound))


def _velocity(value: Any, fail) -> tuple[float, float]:
    """An obstacle's ``velocity = [vx, vy]``: finite, speed at most LIMITS.obstacle_speed."""
    if not isinstance(value, list) or len(value) != 2:
        raise fail("velocity", f"must be a pair [vx, vy] in m/s, got {_short(value)}")
    bound = LIMITS.obstacle_speed
    vx, vy = (_number(v, fail, "velocity", bound) for v in value)
    if math.hypot(vx, vy) > bound:
        raise fail("velocity", f"speed must be <= {bound:g} m/s, got {math.hypot(vx, vy):.6g}")
    return (vx, vy)


def _obstacle(source: str, index: int, table: Any) -> Obstacle:
    path = f"obstacles[{index}]"
    if not isinstance(table, Mapping):
        raise ScenarioError(source, path, "must be a table with 'polygon' or 'circle'")
    r = _Reader(source, table, path)
    r.allow({"polygon", "circle", "velocity"})
    if ("polygon" in table) == ("circle" in table):
        raise ScenarioError(source, path, "needs exactly one of 'polygon' or 'circle'")
    if "polygon" in table:
        vertices = table["polygon"]
        if not isinstance(vertices, list):
            raise r.fail("polygon", "must be a list of [x, y] points")
        if len(vertices) > LIMITS.vertices:
            raise r.fail("polygon", f"more than {LIMITS.vertices} vertices ({len(vertices)})")
        obstacle = Obstacle(vertices=tuple(_point(v, r.fail, "polygon") for v in vertices))
    else:
        c = r.sub("circle", required=True)
        c.allow({"center", "radius"})
        if "center" not in c.table:
            raise c.fail("center", "missing")
        obstacle = Obstacle(
            center=_point(c.table["center"], c.fail, "center"),
            radius=c.number("radius", bound=LIMITS.length, positive=True),
        )
    if "velocity" in table:
        obstacle = replace(obstacle, velocity=_velocity(table["velocity"], r.fail))
    try:
        obstacle.polygon()
    except ValueError as exc:
        key = "polygon" if obstacle.vertices is not None else "circle"
        raise r.fail(key, str(exc)) from None
    return obstacle


# [planner] settings whose value is one of a few names
NAMED_SETTINGS: dict[str, tuple[str, ...]] = {
    "mode": ("variable", "constant"),
    "budget": BUDGETS,
    "codegen": CODEGEN_MODES,
    "solver": SOLVERS,
    "footprint": FOOTPRINTS,
    "low_speed_model": LOW_SPEED_MODELS,
}


def _one_of(names: tuple[str, ...]) -> str:
    """'a' or 'b'; 'a', 'b' or 'c'."""
    quoted = [repr(n) for n in names]
    return f"{', '.join(quoted[:-1])} or {quoted[-1]}"


def _planner(reader: _Reader | None) -> tuple[tuple[str, Any], ...]:
    if reader is None:
        return ()
    reader.allow(OVERRIDE_KEYS)
    out = []
    for key, value in reader.table.items():
        if key in NAMED_SETTINGS:
            allowed = NAMED_SETTINGS[key]
            if value not in allowed:
                raise reader.fail(key, f"must be {_one_of(allowed)}, got {value!r}")
        elif key in ("warm_start", "warm_start_duals", "prune"):
            if not isinstance(value, bool):
                raise reader.fail(key, f"must be true or false, got {value!r}")
        elif key in INTEGER_LIMITS:
            value = _number(value, reader.fail, key, INTEGER_LIMITS[key])
            if value != int(value):
                raise reader.fail(key, f"must be an integer, got {value}")
            value = int(value)
        else:
            value = _number(value, reader.fail, key, TIME_LIMITS.get(key, LIMITS.planner_value))
            if key == "t_exec" and value < LIMITS.t_exec_min:
                raise reader.fail(key, f"must be >= {LIMITS.t_exec_min:g} s, got {value:g}")
        out.append((key, value))
    return tuple(sorted(out))


def parse(text: str, source: str = "<scenario>", default_name: str = "scenario") -> Scenario:
    """Parse and validate a scenario from TOML text (bounds: ``agv_core.sim.limits``)."""
    data = _toml(text, source)
    root = _Reader(source, data, "")
    root.allow({"name", "start", "goal", "obstacles", "lidar", "planner", "sim"})
    start, goal = _start(root.sub("start", required=True)), _goal(root.sub("goal", required=True))
    obstacles = _obstacles(source, data.get("obstacles", []))
    lidar = _lidar(root.sub("lidar", required=False))
    planner = _planner(root.sub("planner", required=False))
    sim = root.sub("sim", required=False)
    max_time = 60.0
    if sim is not None:
        sim.allow({"max_time"})
        max_time = sim.number("max_time", 60.0, bound=LIMITS.max_time, positive=True)
    scenario = Scenario(
        root.string("name", default_name), start, goal, obstacles, lidar, planner, max_time
    )
    _check_scan_work(scenario, source)
    _check_settings(scenario, source)
    _check_placement(scenario, source)
    return scenario


def _vertex_count(polygon: object) -> int:
    """The vertices one obstacle counts for the limits and a scan: a polygon's (list of points,
    as read or as kept), else a circle's CIRCLE_SIDES."""
    return len(polygon) if isinstance(polygon, (list, tuple)) else CIRCLE_SIDES


def _check_scan_work(scenario: Scenario, source: str) -> None:
    vertices = sum(_vertex_count(o.vertices) for o in scenario.obstacles)
    rays = scenario.lidar.n_rays
    if rays * vertices > LIMITS.lidar_work:
        raise ScenarioError(
            source,
            "lidar",
            f"{rays} rays over {vertices} obstacle vertices: more than {LIMITS.lidar_work:.0e} "
            "ray-vertex pairs per scan (fewer rays or simpler obstacles)",
        )


def _toml(text: str, source: str) -> dict[str, Any]:
    size = len(text.encode("utf-8", errors="replace"))
    if size > LIMITS.file_bytes:
        raise ScenarioError(source, "", f"larger than {LIMITS.file_bytes} bytes ({size})")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(source, "", f"not valid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(source, "", f"nested deeper than {LIMITS.nesting} levels") from None
    except ValueError as exc:  # an integer beyond Python's digit limit
        raise ScenarioError(source, "", f"not a usable TOML value: {exc}") from None
    path = _too_deep(data)
    if path is not None:
        raise ScenarioError(source, path, f"nested deeper than {LIMITS.nesting} levels")
    return data


def _too_deep(data: dict[str, Any]) -> str | None:
    """The dotted path of the first value nested deeper than the limit, else None."""
    stack: list[tuple[Any, str, int]] = [(data, "", 0)]
    while stack:
        value, path, depth = stack.pop()
        if depth > LIMITS.nesting:
            return path
        if isinstance(value, Mapping):
            stack.extend(
                (v, f"{path}.{k}" if path else str(k), depth + 1) for k, v in value.items()
            )
        elif isinstance(value, list):
            stack.extend((v, f"{path}[{i}]", depth + 1) for i, v in enumerate(value))
    return None


def _start(s: _Reader) -> Start:
    s.allow({"x", "y", "heading_deg", "speed"})
    U_max = LIMITS.speed
    raw = s.table.get("speed")
    if isinstance(raw, (int, float)) and not isinstance(raw, bool) and raw > U_max:
        raise s.fail("speed", f"must be <= {U_max:g} m/s (the truck's U_max), got {_short(raw)}")
    speed = s.number("speed", bound=U_max, non_negative=True)
    return Start(
        s.number("x", bound=LIMITS.coordinate),
        s.number("y", bound=LIMITS.coordinate),
        s.number("heading_deg", bound=LIMITS.angle_deg),
        speed,
    )


def _goal(g: _Reader) -> Goal:
    g.allow({"x", "y", "approach_deg", "tolerance"})
    return Goal(
        g.number("x", bound=LIMITS.coordinate),
        g.number("y", bound=LIMITS.coordinate),
        approach_deg=g.number("approach_deg", 90.0, bound=LIMITS.angle_deg),
        tolerance=g.number("tolerance", 5.0, bound=LIMITS.length, positive=True),
    )


def _obstacles(source: str, raw: Any) -> tuple[Obstacle, ...]:
    if not isinstance(raw, list):
        raise ScenarioError(source, "obstacles", "must be an array of tables ([[obstacles]])")
    if len(raw) > LIMITS.obstacles:
        raise ScenarioError(source, "obstacles", f"more than {LIMITS.obstacles} ({len(raw)})")
    vertices = sum(_vertex_count(o.get("polygon") if isinstance(o, Mapping) else None) for o in raw)
    if vertices > LIMITS.total_vertices:
        raise ScenarioError(
            source, "obstacles", f"more than {LIMITS.total_vertices} vertices in all ({vertices})"
        )
    return tuple(_obstacle(source, i, o) for i, o in enumerate(raw))


def _lidar(reader: _Reader | None) -> LidarParams:
    if reader is None:
        return LidarParams()
    reader.allow({"range", "resolution_deg", "fov_deg", "noise_std", "dropout", "seed"})
    default = LidarParams()
    seed = reader.number("seed", default.seed, bound=MAX_SEED, non_negative=True)
    if seed != int(seed):
        raise reader.fail("seed", f"must be a whole number, got {seed:g}")
    values = (
        reader.number("range", default.range, bound=LIMITS.lidar_range),
        reader.number("resolution_deg", default.resolution_deg, bound=LIMITS.angle_deg),
        reader.number("fov_deg", default.fov_deg, bound=LIMITS.angle_deg),
        reader.number("noise_std", default.noise_std, bound=MAX_NOISE_STD, non_negative=True),
        reader.number("dropout", default.dropout, bound=MAX_DROPOUT, non_negative=True),
        int(seed),
    )
    try:
        lidar = LidarParams(*values)
    except ValueError as exc:  # "LidarParams.<field>: <problem>"
        field_name, _, problem = str(exc).partition(": ")
        raise reader.fail(field_name.rpartition(".")[2], problem) from None
    if lidar.n_rays > LIMITS.lidar_rays:
        raise reader.fail(
            "resolution_deg",
            f"gives {lidar.n_rays} rays over {lidar.fov_deg:g} deg, more than {LIMITS.lidar_rays}",
        )
    return lidar


def _check_settings(scenario: Scenario, source: str) -> None:
    try:
        scenario.planner_settings()
        scenario.region_settings()
    except ValueError as exc:
        raise ScenarioError(source, "planner", str(exc)) from None


def _check_placement(scenario: Scenario, source: str) -> None:
    hit = scenario.start_blockers()
    if hit:
        raise ScenarioError(source, "start", f"the truck at the start touches obstacles[{hit[0]}]")
    inside = scenario.world().contains_point(scenario.goal.x, scenario.goal.y)
    if inside:
        raise ScenarioError(source, "goal", f"the goal lies inside obstacles[{inside[0]}]")
    start, goal = scenario.start, scenario.goal
    distance = math.hypot(goal.x - start.x, goal.y - start.y)
    if distance <= goal.tolerance:
        raise ScenarioError(
            source,
            "goal",
            f"{distance:.3g} m from the start, within its tolerance ({goal.tolerance:g} m): "
            "the run would end before it starts",
        )


def load(path: str | Path) -> Scenario:
    """Read and validate a scenario file (the name defaults to the file's stem)."""
    path = Path(path)
    try:
        if not stat.S_ISREG(path.stat().st_mode):
            raise ScenarioError(str(path), "", "not a regular file")
        with path.open("rb") as file:
            raw = file.read(LIMITS.file_bytes + 1)
        text = raw.decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(str(path), "", f"cannot read: {exc}") from None
    if len(raw) > LIMITS.file_bytes:
        raise ScenarioError(str(path), "", f"larger than {LIMITS.file_bytes} bytes")
    return parse(text, str(path), path.stem)


# ---------------------------------------------------------------------------------------------
# Writing


def to_toml(scenario: Scenario) -> dict[str, Any]:
    data: dict[str, Any] = {
        "name": scenario.name,
        "start": {k: getattr(scenario.start, k) for k in ("x", "y", "heading_deg", "speed")},
        "goal": {k: getattr(scenario.goal, k) for k in ("x", "y", "approach_deg", "tolerance")},
        "lidar": _lidar_table(scenario.lidar),
        "sim": {"max_time": scenario.max_time},
    }
    if scenario.planner:
        data["planner"] = dict(scenario.planner)
    if scenario.obstacles:
        data["obstacles"] = [o.to_toml() for o in scenario.obstacles]
    return data


def _lidar_table(lidar: LidarParams) -> dict[str, Any]:
    keys = ("range", "resolution_deg", "fov_deg")
    if lidar.noisy:
        keys += ("noise_std", "dropout", "seed")
    return {k: getattr(lidar, k) for k in keys}


def dumps(scenario: Scenario) -> str:
    """The scenario as TOML; each obstacle's shape on one line (``polygon = [[x, y], ...]``),
    its velocity, if it moves, on the next."""
    data = to_toml(scenario)
    obstacles = data.pop("obstacles", [])
    text = tomli_w.dumps(data)
    for obstacle in obstacles:
        text += "\n[[obstacles]]\n"
        text += "".join(f"{key} = {_inline(value)}\n" for key, value in obstacle.items())
    return text


def _inline(value: Any) -> str:
    """A list of numbers (nested) or a table of them as one line of TOML."""
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_inline(v)}" for k, v in value.items()) + " }"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_inline(v) for v in value) + "]"
    return tomli_w.dumps({"v": value}).split("=", 1)[1].strip()


def save(scenario: Scenario, path: str | Path) -> None:
    Path(path).write_text(dumps(scenario), encoding="utf-8")
