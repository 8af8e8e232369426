"""``agv import commonroad``: a CommonRoad XML scenario as a scenario file (docs/scenarios.md).

commonroad-io (the optional extra ``commonroad``) reads the file; it is imported when a file is
converted, never at start-up. What maps to what:

- the road: the union of all lanelet polygons; thin strips along its outline, outside it, are
  obstacles (cut into tiles, so that every piece is a simple polygon within the file's limits);
- static obstacles: their shapes at their initial state; dynamic obstacles: their shapes at their
  initial state, moving at their initial velocity (the speed along the orientation, constant;
  their trajectories are dropped), or standing there with ``frozen``; environment obstacles:
  their shapes;
- the start: the planning problem's initial state, CommonRoad's reference point (the centre of
  the vehicle) taken as the centre of the truck's body, so that the planning point (the front
  axle centre) lies ``BODY_CENTRE_TO_FRONT_AXLE`` ahead of it;
- the goal: the centre of the goal region's position, its orientation if given, the tolerance
  from the region's size; a goal given only in time becomes a point along the lane ahead.

Every converted scenario goes through ``agv_core.sim.scenario.parse`` before it is written, so a
file written here loads like any other.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import re
import stat
import tempfile
import textwrap
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon, box
from shapely.geometry.base import BaseGeometry

from agv_core.sensing.obstacles import polygon as checked_polygon
from agv_core.sim.limits import LIMITS
from agv_core.sim.scenario import Goal, Obstacle, Scenario, ScenarioError, Start, dumps, parse
from agv_core.sim.world import footprint
from agv_core.vehicle.params import VehicleParams

INSTALL = "pip install -e '.[commonroad]' (in a checkout) or pip install 'agv-mpc[commonroad]'"
TRUCK = VehicleParams()
# CommonRoad's reference point (the vehicle's centre) -> the truck's front axle centre [m]
BODY_CENTRE_TO_FRONT_AXLE = TRUCK.length / 2.0 - TRUCK.front_overhang
STRIP_WIDTH = 0.3  # [m] road boundary strips, outside the road
TILE = 40.0  # [m] the strips are cut along a grid of this size
PIECE_VERTICES = 200  # a piece with more (or with a hole) is cut in two, again and again
CLEARANCE = 0.1  # [m] strips kept this far from the truck's body at the start and the goal
JOIN = 0.01  # [m] gaps between lanelets narrower than twice this are closed
SIMPLIFY = 0.02  # [m] the road's outline is simplified within this
GRID = 1.0e-4  # [m] coordinates are written to this precision
MIN_AREA = 1.0e-6  # [m^2] slivers smaller than this are dropped
MIN_TOLERANCE = 0.5  # [m] the smallest goal tolerance written
TIME_GOAL_MIN_AHEAD = 30.0  # [m] a goal given only in time lies at least this far ahead
ROAD_END_MARGIN = 5.0  # [m] ... and at least this far before the end of the lane
MIN_MAX_TIME = 60.0  # [s]
APPROACH_WEIGHT = 0.01  # [planner] w_I2_approach: a goal a lane wide is passed on its line
TURN_SPEED = 3.0  # [planner] U_turn [m/s]: street corners are taken at walking speed
MAX_FILE_BYTES = 64 * 1024 * 1024


class ConversionError(ValueError):
    """A file that cannot be converted; the message is one line naming the file and the problem."""


@dataclass(frozen=True)
class Converted:
    """A converted scenario, the text written for it and a one-line summary."""

    scenario: Scenario
    text: str
    summary: str


# ---------------------------------------------------------------------------------------------
# Entry points


def convert_file(
    path: Path, out: Path, problem: int | None = None, frozen: bool = False
) -> Converted:
    """Convert ``path`` (CommonRoad XML) and write the scenario file ``out`` atomically."""
    converted = convert(path, problem, source=str(out), frozen=frozen)
    _write_atomically(out, converted.text)
    return converted


def convert(
    path: Path, problem: int | None = None, source: str = "<converted>", frozen: bool = False
) -> Converted:
    """Read ``path`` and convert its planning problem ``problem`` (default: the lowest id);
    ``frozen``: dynamic obstacles stand at their initial occupancy instead of moving."""
    path = Path(path)
    _require_commonroad()
    cr_scenario, problems, unknown_motion = _read(path)
    planning_problem = _problem(problems, problem, path)
    pid = planning_problem.planning_problem_id
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return _convert(path, cr_scenario, planning_problem, source, frozen, unknown_motion)
        except ConversionError as exc:
            raise ConversionError(f"{path}: planning problem {pid}: {exc}") from None


def _require_commonroad() -> None:
    try:
        import commonroad.common.file_reader  # noqa: F401
    except ImportError:
        raise ConversionError(f"commonroad-io is not installed: {INSTALL}") from None


# ---------------------------------------------------------------------------------------------
# Reading


def _read(path: Path):
    """The scenario, its planning problems and the ids of the dynamic obstacles whose initial
    state in the file has no velocity or no orientation (the reader fills in 0 for either)."""
    try:
        info = path.stat()
    except FileNotFoundError:
        raise ConversionError(f"{path}: no such file") from None
    except OSError as exc:
        raise ConversionError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if not stat.S_ISREG(info.st_mode):
        raise ConversionError(f"{path}: not a regular file")
    if info.st_size > MAX_FILE_BYTES:
        raise ConversionError(f"{path}: larger than {MAX_FILE_BYTES} bytes ({info.st_size})")
    try:
        root = ElementTree.parse(path).getroot()
    except ElementTree.ParseError as exc:
        raise ConversionError(f"{path}: not CommonRoad XML (not XML: {exc})") from None
    except OSError as exc:
        raise ConversionError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if root.tag != "commonRoad":
        raise ConversionError(
            f"{path}: not CommonRoad XML (the root element is <{root.tag}>, not <commonRoad>)"
        )
    from commonroad import SUPPORTED_COMMONROAD_VERSIONS
    from commonroad.common.file_reader import CommonRoadFileReader

    version = root.get("commonRoadVersion")
    if version not in SUPPORTED_COMMONROAD_VERSIONS:
        supported = ", ".join(sorted(SUPPORTED_COMMONROAD_VERSIONS))
        raise ConversionError(
            f"{path}: CommonRoad version {version!r} is not supported (supported: {supported})"
        )
    logger = logging.getLogger("commonroad")
    level = logger.level
    logger.setLevel(logging.CRITICAL + 1)  # the reader logs what it fills in by default
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cr_scenario, problems = CommonRoadFileReader(str(path)).open()
    except Exception as exc:  # the reader asserts, raises bare Exceptions, KeyErrors ...
        raise ConversionError(
            f"{path}: not a CommonRoad scenario commonroad-io can read "
            f"({type(exc).__name__}: {_one_line(exc)})"
        ) from None
    finally:
        logger.setLevel(level)
    return cr_scenario, problems, _without_motion(root)


def _without_motion(root: ElementTree.Element) -> frozenset[int]:
    """Ids of the ``<dynamicObstacle>`` elements whose ``<initialState>`` lacks a
    ``<velocity>`` or an ``<orientation>``."""
    ids = set()
    for element in root.iter("dynamicObstacle"):
        state = element.find("initialState")
        if state is None or state.find("velocity") is None or state.find("orientation") is None:
            with contextlib.suppress(TypeError, ValueError):
                ids.add(int(element.get("id")))
    return frozenset(ids)


def _problem(problems, problem: int | None, path: Path):
    by_id = problems.planning_problem_dict
    ids = ", ".join(str(i) for i in sorted(by_id)) or "none"
    if problem is None:
        if not by_id:
            raise ConversionError(f"{path}: has no planning problem")
        return by_id[min(by_id)]
    if problem not in by_id:
        raise ConversionError(f"{path}: no planning problem {problem} (it has: {ids})")
    return by_id[problem]


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or "no message"
    return text if len(text) <= 200 else f"{text[:197]}..."


# ---------------------------------------------------------------------------------------------
# Converting


@dataclass
class _Labelled:
    """Obstacles in the order written, with what each came from (for comments and errors)."""

    obstacles: list[Obstacle]
    labels: list[str]

    def add(self, label: str, obstacles: list[Obstacle]) -> None:
        self.obstacles.extend(obstacles)
        self.labels.extend([label] * len(obstacles))


def _convert(
    path: Path, cr, planning_problem, source: str, frozen: bool, unknown_motion: frozenset[int]
) -> Converted:
    pid = planning_problem.planning_problem_id
    init = planning_problem.initial_state
    ref = _position(init.position)
    psi = _value(init.orientation, "the initial orientation")
    speed = _value(init.velocity, "the initial velocity")
    front = (
        ref[0] + BODY_CENTRE_TO_FRONT_AXLE * math.cos(psi),
        ref[1] + BODY_CENTRE_TO_FRONT_AXLE * math.sin(psi),
    )
    start = Start(_r(front[0]), _r(front[1]), _r(math.degrees(psi)), _r(speed))
    t0 = _time(init.time_step, "the initial time step")
    network = cr.lanelet_network
    goal, goal_note, t_end = _goal(planning_problem, network, start, ref, psi, speed, t0, cr.dt)

    labelled = _Labelled([], [])
    keep_clear = shapely.union(
        footprint(start.x, start.y, start.psi, TRUCK).buffer(CLEARANCE),
        Point(goal.x, goal.y).buffer(CLEARANCE),
    )
    road = _road(network)
    strips = _strips(road, keep_clear) if road is not None else []
    labelled.add("road boundary", [Obstacle(vertices=_vertices(p)) for p in strips])
    n_strips = len(strips)
    ego = planning_problem.ego_id
    static = [o for o in cr.static_obstacles if o.obstacle_id != ego]
    dynamic = [o for o in cr.dynamic_obstacles if o.obstacle_id != ego]
    for o in static:
        occupancy = o.obstacle_shape.compute_occupancy(o.initial_state)
        labelled.add(f"static obstacle {o.obstacle_id}", _from_occupancy(occupancy))
    standing = []  # dynamic obstacles whose initial state has no velocity or orientation
    for o in dynamic:
        occupancy = o.obstacle_shape.compute_occupancy(o.initial_state)
        label = f"dynamic obstacle {o.obstacle_id}"
        velocity = None
        if not frozen and o.obstacle_id not in unknown_motion:
            velocity = _initial_velocity(o.initial_state, label)
        if velocity is None and not frozen:
            standing.append(o.obstacle_id)
        pieces = _from_occupancy(occupancy)
        if velocity is not None and velocity != (0.0, 0.0):
            pieces = [replace(piece, velocity=velocity) for piece in pieces]
        labelled.add(label, pieces)
    environment = list(cr.environment_obstacle)
    for o in environment:
        labelled.add(f"environment obstacle {o.obstacle_id}", _from_occupancy(o.occupancy))

    max_time = MIN_MAX_TIME
    if t_end is not None:
        max_time = max(MIN_MAX_TIME, math.ceil(2.0 * (t_end - t0) * cr.dt))
    max_time = float(min(max_time, LIMITS.max_time))
    name = f"{cr.scenario_id} problem {pid}"[: LIMITS.name_chars]
    planner = (("U_turn", TURN_SPEED), ("w_I2_approach", APPROACH_WEIGHT))
    scenario = Scenario(
        name, start, goal, tuple(labelled.obstacles), planner=planner, max_time=max_time
    )
    header = _header(
        path=path,
        cr=cr,
        pid=pid,
        ref=ref,
        start=start,
        goal_note=goal_note,
        labelled=labelled,
        n_strips=n_strips,
        n_lanelets=len(network.lanelets),
        static=static,
        dynamic=dynamic,
        frozen=frozen,
        standing=standing,
        environment=environment,
        t0=t0,
        max_time=max_time,
    )
    text = header + dumps(scenario)
    try:
        parsed = parse(text, source, default_name=name)
    except ScenarioError as exc:
        raise ConversionError(
            "the converted scenario is outside the limits of docs/scenarios.md: "
            + _named(f"{exc.where}: {exc.problem}" if exc.where else exc.problem, labelled)
        ) from None
    moving = sum(1 for o in labelled.obstacles if o.moving)
    dynamic_note = (
        f"{len(dynamic)} dynamic frozen" if frozen else f"{len(dynamic)} dynamic ({moving} moving)"
    )
    summary = (
        f"{len(labelled.obstacles)} obstacles ({n_strips} road boundary strips, "
        f"{len(static)} static, {dynamic_note}, {len(environment)} environment); "
        f"start ({start.x:g}, {start.y:g}) at {start.speed:g} m/s, goal ({goal.x:g}, {goal.y:g})"
    )
    return Converted(parsed, text, summary)


def _named(message: str, labelled: _Labelled) -> str:
    """The message with what each ``obstacles[i]`` it mentions came from."""

    def name(match: re.Match) -> str:
        i = int(match.group(1))
        label = labelled.labels[i] if i < len(labelled.labels) else "?"
        return f"{match.group(0)} ({label})"

    return re.sub(r"obstacles\[(\d+)\]", name, message)


def _value(value: Any, what: str) -> float:
    """An exact value, or the middle of an interval."""
    if value is None:
        raise ConversionError(f"{what} is missing")
    if hasattr(value, "start") and hasattr(value, "end"):
        value = 0.5 * (value.start + value.end)
    value = float(value)
    if not math.isfinite(value):
        raise ConversionError(f"{what} is not finite ({value})")
    return value


def _time(value: Any, what: str) -> float:
    return _value(0 if value is None else value, what)


def _position(position: Any) -> tuple[float, float]:
    """An exact position, or the centre of an uncertain one (an occupancy)."""
    if hasattr(position, "shapely_object"):
        c = _centre(position)
        return (float(c.x), float(c.y))
    xy = np.asarray(position, dtype=float).reshape(-1)
    if xy.size != 2 or not np.all(np.isfinite(xy)):
        raise ConversionError(f"the initial position is not a finite point ({position!r})")
    return (float(xy[0]), float(xy[1]))


def _r(value: float) -> float:
    """Rounded to the precision written (0.1 mm, or 1e-4 of a degree or an m/s)."""
    return round(float(value), 4) + 0.0


# ---------------------------------------------------------------------------------------------
# Obstacles


def _initial_velocity(state, label: str) -> tuple[float, float] | None:
    """A dynamic obstacle's velocity [m/s, world frame]: its initial speed along its initial
    orientation (the middle of an interval), rounded like the coordinates; ``None`` when the
    state has no velocity or no orientation.

    The importer writes CommonRoad's coordinates as they are (no translation or rotation), so
    the world frame is CommonRoad's. A speed above ``LIMITS.obstacle_speed`` is refused;
    rounding never lifts one within it above it (such a pair is rounded towards zero)."""
    if not (_has(state, "velocity") and _has(state, "orientation")):
        return None
    try:
        speed = _value(state.velocity, "the initial velocity")
        theta = _value(state.orientation, "the initial orientation")
    except ConversionError as exc:
        raise ConversionError(f"{label}: {exc}") from None
    bound = LIMITS.obstacle_speed
    if abs(speed) > bound:
        raise ConversionError(
            f"{label}: initial speed {abs(speed):g} m/s is above the limit for a moving obstacle "
            f"({bound:g} m/s, docs/scenarios.md)"
        )
    vx, vy = speed * math.cos(theta), speed * math.sin(theta)
    rounded = (_r(vx), _r(vy))
    if math.hypot(*rounded) > bound:
        rounded = (_r(math.trunc(vx * 1.0e4) / 1.0e4), _r(math.trunc(vy * 1.0e4) / 1.0e4))
    return rounded


def _from_occupancy(occupancy) -> list[Obstacle]:
    from commonroad.geometry.occupancy.circle_occupancy import CircleOccupancy
    from commonroad.geometry.occupancy.occupancy_group import OccupancyGroup

    if isinstance(occupancy, OccupancyGroup):
        return [o for part in occupancy.occupancies for o in _from_occupancy(part)]
    if isinstance(occupancy, CircleOccupancy):
        c = occupancy.circle_center
        return [Obstacle(center=(_r(c.x), _r(c.y)), radius=_r(occupancy.radius))]
    return [Obstacle(vertices=_vertices(p)) for p in _polygons(occupancy.shapely_object)]


def _polygons(geometry: BaseGeometry) -> list[Polygon]:
    """The polygons of a geometry of any kind, without the slivers."""
    out = []
    for part in shapely.get_parts(geometry):
        if isinstance(part, Polygon):
            if part.area > MIN_AREA:
                out.append(part)
        elif hasattr(part, "geoms"):
            out.extend(_polygons(part))
    return out


def _vertices(p: Polygon) -> tuple[tuple[float, float], ...]:
    return tuple((_r(x), _r(y)) for x, y in p.exterior.coords[:-1])


# ---------------------------------------------------------------------------------------------
# The road


def _road(network) -> BaseGeometry | None:
    """The union of all lanelet polygons, small gaps between them closed."""
    parts = []
    for lanelet in network.lanelets:
        shape = lanelet.polygon.shapely_object
        if not shape.is_valid:
            shape = shapely.make_valid(shape)
        parts.append(shape.buffer(JOIN, join_style="mitre"))
    if not parts:
        return None
    road = shapely.union_all(parts).buffer(-JOIN, join_style="mitre")
    return road if not road.is_empty else None


def _strips(road: BaseGeometry, keep_clear: BaseGeometry) -> list[Polygon]:
    """Strips ``STRIP_WIDTH`` wide along the road's outline (outer edges and holes), just outside,
    clear of ``keep_clear``, cut into simple polygons of at most ``PIECE_VERTICES`` vertices."""
    # The outline simplified within SIMPLIFY, then offset outward by as much, contains the road:
    # fewer vertices, and the strips start at most 2 * SIMPLIFY outside the road's edge.
    edge = road.simplify(SIMPLIFY).buffer(SIMPLIFY, join_style="mitre")
    band = edge.buffer(STRIP_WIDTH, join_style="mitre", mitre_limit=2.0).difference(edge)
    band = band.difference(keep_clear)
    if band.is_empty:
        return []
    minx, miny, maxx, maxy = band.bounds
    xs = np.arange(math.floor(minx / TILE) * TILE, maxx, TILE)
    ys = np.arange(math.floor(miny / TILE) * TILE, maxy, TILE)
    tiles = np.array([box(x, y, x + TILE, y + TILE) for x in xs for y in ys], dtype=object)
    shapely.prepare(band)
    tiles = tiles[shapely.intersects(band, tiles)]
    pieces: list[Polygon] = []
    for part in shapely.intersection(band, tiles):
        for p in _polygons(part):
            pieces.extend(_split(p))
    out = []
    for p in pieces:
        for q in _polygons(shapely.set_precision(p, GRID)):
            if q.interiors:  # snapping closed a gap into a hole: cut again
                out.extend(r for r in _split(q) if _usable(r))
            elif _usable(q):
                out.append(q)
    return out


def _split(p: Polygon, depth: int = 0) -> list[Polygon]:
    """``p`` cut in halves across its longer side until no piece has a hole or too many
    vertices."""
    if (not p.interiors and len(p.exterior.coords) - 1 <= PIECE_VERTICES) or depth > 40:
        return [p]
    minx, miny, maxx, maxy = p.bounds
    if maxx - minx >= maxy - miny:
        mid = 0.5 * (minx + maxx)
        halves = (box(minx - 1, miny - 1, mid, maxy + 1), box(mid, miny - 1, maxx + 1, maxy + 1))
    else:
        mid = 0.5 * (miny + maxy)
        halves = (box(minx - 1, miny - 1, maxx + 1, mid), box(minx - 1, mid, maxx + 1, maxy + 1))
    out = []
    for half in halves:
        for q in _polygons(p.intersection(half)):
            out.extend(_split(q, depth + 1))
    return out


def _usable(p: Polygon) -> bool:
    """Whether the scenario loader accepts ``p`` as written (rounded) as an obstacle."""
    if p.interiors or len(p.exterior.coords) - 1 > LIMITS.vertices:
        return False
    try:
        checked_polygon(_vertices(p))
    except ValueError:
        return False
    return True


# ---------------------------------------------------------------------------------------------
# The goal


def _goal(pp, network, start: Start, ref, psi: float, speed: float, t0: float, dt: float):
    """The goal, a sentence on how it was chosen, and the goal's last time step (or None)."""
    states = pp.goal.state_list
    if not states:
        raise ConversionError("the goal region has no goal state")
    index = next((i for i, s in enumerate(states) if _has(s, "position")), None)
    state = states[index if index is not None else 0]
    t_end = None
    if _has(state, "time_step"):
        ts = state.time_step
        t_end = float(ts.end) if hasattr(ts, "end") else float(ts)
    lanelets = (pp.goal.lanelets_of_goal_position or {}).get(index) if index is not None else None
    if lanelets:
        lanelet = network.find_lanelet_by_id(lanelets[0])
        centre = _polyline(lanelet.center_vertices)
        point = centre.interpolate(0.5 * centre.length)
        tolerance = _half_width(lanelet, point)
        heading = _tangent(centre, 0.5 * centre.length)
        note = (
            f"the goal region is lanelet {lanelets[0]}"
            + (f" (of {', '.join(map(str, lanelets))})" if len(lanelets) > 1 else "")
            + ": the goal is the middle of its centre line, the tolerance half its width there"
        )
    elif index is not None:
        point, tolerance, note = _region_centre(state.position)
        heading = _lane_heading(network, point, start)
    else:
        point, tolerance, heading, note = _time_goal(network, state, start, ref, psi, speed, t0, dt)
    tolerance = min(max(tolerance, MIN_TOLERANCE), LIMITS.length)
    if _has(state, "orientation"):
        approach = _value(state.orientation, "the goal orientation")
        note += "; the approach direction is the middle of the goal's orientation interval"
    elif heading is not None:
        approach = heading
        note += "; the approach direction is the lane's direction there (no goal orientation)"
    else:
        approach = math.atan2(point.y - start.y, point.x - start.x)
        note += "; the approach direction is from the start to the goal (no goal orientation)"
    goal = Goal(
        _r(point.x), _r(point.y), approach_deg=_r(math.degrees(approach)), tolerance=_r(tolerance)
    )
    return goal, note, t_end


def _has(state, attr: str) -> bool:
    return getattr(state, attr, None) is not None


def _centre(occupancy) -> Point:
    from commonroad.geometry.occupancy.circle_occupancy import CircleOccupancy
    from commonroad.geometry.occupancy.occupancy_group import OccupancyGroup
    from commonroad.geometry.occupancy.rect_occupancy import RectOccupancy

    if isinstance(occupancy, OccupancyGroup):
        return _centre(occupancy.occupancies[0])
    if isinstance(occupancy, RectOccupancy):
        return occupancy.rect_center
    if isinstance(occupancy, CircleOccupancy):
        return occupancy.circle_center
    shape = occupancy.shapely_object
    c = shape.centroid
    return c if shape.contains(c) else shape.representative_point()


def _region_centre(occupancy) -> tuple[Point, float, str]:
    from commonroad.geometry.occupancy.circle_occupancy import CircleOccupancy
    from commonroad.geometry.occupancy.occupancy_group import OccupancyGroup
    from commonroad.geometry.occupancy.rect_occupancy import RectOccupancy

    if isinstance(occupancy, OccupancyGroup):
        point, tolerance, note = _region_centre(occupancy.occupancies[0])
        return point, tolerance, note + " (the first shape of the goal's shape group)"
    point = _centre(occupancy)
    if isinstance(occupancy, RectOccupancy):
        tolerance = 0.5 * min(occupancy.length, occupancy.width)
        note = (
            f"the goal region is a {occupancy.length:g} x {occupancy.width:g} m rectangle: "
            "the goal is its centre, the tolerance half its shorter side"
        )
    elif isinstance(occupancy, CircleOccupancy):
        tolerance = float(occupancy.radius)
        note = "the goal region is a circle: the goal is its centre, the tolerance its radius"
    else:
        tolerance = float(occupancy.shapely_object.exterior.distance(point))
        note = (
            "the goal region is a polygon: the goal is its centroid (or a point inside it), "
            "the tolerance the distance from there to its edge"
        )
    return point, tolerance, note


def _polyline(vertices) -> LineString:
    xy = np.asarray(vertices, dtype=float)
    keep = np.ones(len(xy), dtype=bool)
    keep[1:] = np.any(np.diff(xy, axis=0) != 0.0, axis=1)
    return LineString(xy[keep])


def _tangent(line: LineString, s: float) -> float:
    a = line.interpolate(max(s - 0.5, 0.0))
    b = line.interpolate(min(s + 0.5, line.length))
    return math.atan2(b.y - a.y, b.x - a.x)


def _half_width(lanelet, point: Point) -> float:
    left = _polyline(lanelet.left_vertices).distance(point)
    right = _polyline(lanelet.right_vertices).distance(point)
    return float(min(left, right))


def _lanelets_at(network, point: Point) -> list:
    ids = network.find_lanelet_by_position([np.array([point.x, point.y])])[0]
    return [network.find_lanelet_by_id(i) for i in ids]


def _lane_heading(network, point: Point, start: Start) -> float | None:
    """The direction of the lanelet at ``point`` closest to the direction from the start."""
    towards = math.atan2(point.y - start.y, point.x - start.x)
    best = None
    for lanelet in _lanelets_at(network, point):
        centre = _polyline(lanelet.center_vertices)
        heading = _tangent(centre, centre.project(point))
        off = abs(_wrap(heading - towards))
        if best is None or off < best[0]:
            best = (off, heading)
    return None if best is None else best[1]


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _time_goal(network, state, start: Start, ref, psi: float, speed: float, t0: float, dt: float):
    """A goal given only in time: a point along the start's lane (and its successors) ahead."""
    here = Point(ref)
    candidates = _lanelets_at(network, here)
    if not candidates:
        raise ConversionError("the goal is given only in time and the start lies on no lanelet")

    def misalignment(lanelet) -> float:
        centre = _polyline(lanelet.center_vertices)
        return abs(_wrap(_tangent(centre, centre.project(here)) - psi))

    first = min(candidates, key=misalignment)
    chain, points, seen = [first.lanelet_id], [np.asarray(first.center_vertices, float)], set()
    lanelet = first
    seen.add(first.lanelet_id)
    while lanelet.successor and lanelet.successor[0] not in seen:
        lanelet = network.find_lanelet_by_id(lanelet.successor[0])
        seen.add(lanelet.lanelet_id)
        chain.append(lanelet.lanelet_id)
        points.append(np.asarray(lanelet.center_vertices, float))
    path = _polyline(np.concatenate(points))
    s0 = path.project(Point(start.x, start.y))
    t_mid = _time(state.time_step, "the goal time") - t0
    wanted = max(speed * t_mid * dt, TIME_GOAL_MIN_AHEAD)
    s = min(s0 + wanted, path.length - ROAD_END_MARGIN)
    if s - s0 < ROAD_END_MARGIN:
        raise ConversionError(
            f"the goal is given only in time and lane {first.lanelet_id} ends "
            f"{path.length - s0:.3g} m ahead of the start: no room for a goal"
        )
    point = path.interpolate(s)
    widths = [_half_width(la, point) for la in _lanelets_at(network, point)]
    tolerance = max(widths) if widths else MIN_TOLERANCE
    lanes = ", ".join(map(str, chain))
    note = (
        f"the goal is given only in time (time step {_fmt_time(state.time_step)}): the goal is "
        f"the point {s - s0:.1f} m ahead of the start along the centre line of the start's lane "
        f"(lanelets {lanes}), the distance the start speed covers by the middle of the goal "
        f"time (at least {TIME_GOAL_MIN_AHEAD:g} m, at most {ROAD_END_MARGIN:g} m before the "
        "lane ends); the tolerance is half the lane's width there"
    )
    return point, tolerance, _tangent(path, s), note


def _fmt_time(ts) -> str:
    if hasattr(ts, "start"):
        return f"{ts.start}..{ts.end}"
    return str(ts)


# ---------------------------------------------------------------------------------------------
# Writing


def _header(**k) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        cr_version = version("commonroad-io")
    except PackageNotFoundError:
        cr_version = "unknown"
    cr, start, labelled = k["cr"], k["start"], k["labelled"]
    ref = k["ref"]
    n_strips = k["n_strips"]
    static, dynamic, environment = k["static"], k["dynamic"], k["environment"]
    standing = k["standing"]
    if k["frozen"]:
        dynamic_text = (
            f"{len(dynamic)} dynamic obstacles standing at their initial state (--frozen: "
            "their velocities and trajectories are dropped)"
        )
    else:
        dynamic_text = (
            f"{len(dynamic)} dynamic obstacles at their initial state, each moving at its "
            "initial velocity (the speed along the orientation, the middle of an interval; "
            "world frame; constant: the trajectory is dropped)"
        )
        if standing:
            ids = ", ".join(map(str, standing))
            dynamic_text += (
                f"; {len(standing)} of them ({ids}) have no initial velocity or orientation "
                "and stand there"
            )
    paragraphs = [
        f"Converted by `agv import commonroad` (commonroad-io {cr_version}) from "
        f"{Path(k['path']).name}: CommonRoad scenario {cr.scenario_id}, planning problem "
        f"{k['pid']}, time step {k['t0']:g} (dt {cr.dt:g} s).",
        "Start: CommonRoad's reference point, the centre of the vehicle, is taken as the centre "
        f"of the truck's body; the planning point, the front axle centre, lies "
        f"{BODY_CENTRE_TO_FRONT_AXLE:g} m ahead of it along the initial orientation: "
        f"({ref[0]:.4f}, {ref[1]:.4f}) -> ({start.x:g}, {start.y:g}). Heading: the initial "
        "orientation; speed: the initial velocity (the middle of an interval).",
        f"Goal: {k['goal_note']}.",
        "Obstacles: "
        + (
            f"obstacles[0..{n_strips - 1}] are the road boundary: strips {STRIP_WIDTH:g} m wide "
            f"along the outline of the union of the {k['n_lanelets']} lanelets, outside it "
            f"(within {2 * SIMPLIFY * 100:g} cm of its edge), cut "
            f"along a {TILE:g} m grid and kept {CLEARANCE:g} m clear of the truck's body at the "
            "start and of the goal."
            if n_strips
            else "no road boundary (no lanelets)."
        )
        + f" Then {len(static)} static obstacles (their shapes at their initial state), "
        f"{dynamic_text} and {len(environment)} environment obstacles; circles stay circles.",
        f"max_time: {k['max_time']:g} s (twice the goal's latest time, at least "
        f"{MIN_MAX_TIME:g} s). LIDAR: the defaults. Planner: the defaults but "
        f"w_I2_approach = {APPROACH_WEIGHT:g}, so that the truck closes on the goal's lane "
        'before it reaches the goal (docs/planner.md, "The final approach"), and '
        f"U_turn = {TURN_SPEED:g}, so that it slows down for a street corner and turns round it "
        '(docs/planner.md, "Turning at an intersection").',
    ]
    if labelled.labels and n_strips < len(labelled.labels):
        sources = []
        for i in range(n_strips, len(labelled.labels)):
            sources.append(f"[{i}] {labelled.labels[i]}")
        paragraphs.append("Obstacle sources: " + ", ".join(sources) + ".")
    lines = []
    for paragraph in paragraphs:
        lines.extend(textwrap.wrap(paragraph, width=96, break_on_hyphens=False))
    return "".join(f"# {line}\n" for line in lines)


def _write_atomically(out: Path, text: str) -> None:
    out = Path(out)
    directory = out.parent if str(out.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".tmp", dir=directory)
    except OSError as exc:
        raise ConversionError(f"--out {out}: cannot write: {exc.strerror or exc}") from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as file:
            file.write(text)
            file.flush()
            os.fsync(file.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # as open() would have made it
        os.replace(tmp, out)
    except OSError as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise ConversionError(f"--out {out}: cannot write: {exc.strerror or exc}") from None
