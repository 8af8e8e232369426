"""Converted road scenarios: CommonRoad files built with commonroad-io's own API, imported by
``agv import commonroad``'s converter and driven in the closed loop, both modes.

Each road is written to CommonRoad XML (commonroad-io's file writer), converted by
``app.importers.commonroad.convert_file`` (what ``agv import commonroad FILE.xml --out F.toml``
runs) and loaded back from the scenario file it wrote; each run is a ``Simulation`` under the
default work budget, so the same arguments give the same table on any machine. The roads
(lengths in m, speeds in m/s; CommonRoad's start point is the body centre, the front axle lies
1.4 m ahead of it):

- ``straight3_parked_next``: 3 lanes, 10.5 m wide, the truck in the right-hand lane 1.75 m from
  the edge at 22 m/s, a parked car (4.5 x 2 m) in the next lane 13 m ahead (roads-notes);
- ``straight3_parked_own``: the same road, the parked car in the truck's own lane 45 m ahead;
- ``curve2``: 2 lanes, 7 m, 30 m straight then a 60 deg left bend of 120 m radius, 15 m/s;
- ``urban_grid``: 2 lanes, 7 m, a left and then a right 90 deg street corner (kerb radius 6 m),
  40 m between them, 10.5 m/s;
- ``right_turn`` / ``left_turn``: a 4-way intersection of 7 m roads with kerbs of 5 m radius,
  the truck from the south at 7 m/s, turning into the east / west road;
- ``highway``: 3 lanes, 10.5 m, empty, 28 m/s;
- ``staggered``: 2 lanes, 7 m, a car parked at the right kerb 40 m ahead and one at the left
  kerb 25 m beyond it, 10 m/s;
- ``urban_grid_slow``, ``right_turn_slow``, ``left_turn_slow``: the same roads, the truck
  starting at 4 m/s (``SLOW``).

``--set intersections`` runs eight intersections of other geometry instead (``INTERSECTIONS``):
the right and left turns with kerbs of 3 and 8 m radius (3.5 m lanes) and with lanes of 3.25
and 4 m (5 m kerbs), the truck 40 m before the crossing at 7 m/s, the goal 35 m down the cross
road.

    .venv/bin/python bench/roads.py [--set roads|intersections] [--roads ...]
        [--modes variable constant] [--workers 1]
        [--speeds V ...] [--planner KEY=VALUE ...] [--out DIR] [--json out.json]

prints one JSON line per run and the Markdown table of docs/benchmark.md, "Converted roads". With
``--speeds`` each road runs from each of these start speeds instead of its own (the converted
file's ``[start] speed`` replaced; U_threshold follows it), named ``road@speed``. Each
``--planner`` setting is added to the converted file's ``[planner]`` table (as in ``agv bench
fields --planner``), e.g. ``w_I2_approach=0.03`` or ``approach_cone_deg=60``.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np
import shapely
from commonroad.common.common_lanelet import LaneletType
from commonroad.common.file_writer import CommonRoadFileWriter
from commonroad.common.util import AngleInterval, FileFormat, Interval
from commonroad.common.writer.file_writer_interface import OverwriteExistingFile
from commonroad.geometry.obstacle_shapes.rect_obstacle_shape import RectObstacleShape
from commonroad.geometry.occupancy.rect_occupancy import RectOccupancy
from commonroad.planning.goal import GoalRegion
from commonroad.planning.planning_problem import PlanningProblem, PlanningProblemSet
from commonroad.scenario.lanelet import Lanelet
from commonroad.scenario.obstacle import ObstacleType, StaticObstacle
from commonroad.scenario.scenario import Scenario as CRScenario
from commonroad.scenario.scenario import ScenarioID
from commonroad.scenario.state import CustomState, InitialState
from pool import run_cases

from agv_core.planning.plan import Goal
from agv_core.sim.closed_loop import Simulation
from agv_core.sim.limits import LIMITS
from agv_core.sim.scenario import Scenario, ScenarioError, Start, dumps, load, parse
from app.importers.commonroad import convert_file
from app.sweep.command import ArgumentError, parse_overrides

Overrides = tuple[tuple[str, float | bool | str], ...]

LANE = 3.5  # [m]
BODY_TO_AXLE = 1.4  # [m] the front axle ahead of CommonRoad's reference point (the importer)
ARC_STEP = math.radians(2.0)  # arcs as polylines, a vertex every 2 deg
STEP = 2.0  # [m] straight pieces as polylines, a vertex every 2 m
Path2 = list[tuple[str, float, float]]  # ("S", length, 0) or ("A", radius, signed angle)


# ---------------------------------------------------------------------------------------------
# Geometry: a centreline of straights and arcs, lanes offset from it


def centreline(x0: float, y0: float, psi0: float, pieces: Path2) -> np.ndarray:
    """Points (x, y, psi) along straights ("S", length) and arcs ("A", radius, angle; angle
    > 0 turns left) from (x0, y0) heading psi0."""
    pts = [(x0, y0, psi0)]
    for kind, a, b in pieces:
        x, y, psi = pts[-1]
        if kind == "S":
            n = max(1, math.ceil(a / STEP))
            pts += [(x + a * k / n * math.cos(psi), y + a * k / n * math.sin(psi), psi)
                    for k in range(1, n + 1)]  # fmt: skip
        else:
            n = max(1, math.ceil(abs(b) / ARC_STEP))
            side = math.copysign(1.0, b)
            cx, cy = x - side * a * math.sin(psi), y + side * a * math.cos(psi)
            for k in range(1, n + 1):
                p = psi + b * k / n
                pts.append((cx + side * a * math.sin(p), cy - side * a * math.cos(p), p))
    return np.array(pts)


def offset(line: np.ndarray, d: float) -> np.ndarray:
    """The polyline ``d`` metres to the left of the centreline."""
    return np.column_stack(
        [line[:, 0] - d * np.sin(line[:, 2]), line[:, 1] + d * np.cos(line[:, 2])]
    )


def lanes(
    line: np.ndarray, offsets: list[float], first_id: int, width: float = LANE
) -> list[Lanelet]:
    """One lanelet per lane, ``width`` wide, its right edge ``offsets[k]`` to the left of the
    centreline."""
    return [
        Lanelet(
            offset(line, d + width),
            offset(line, d + width / 2),
            offset(line, d),
            first_id + k,
            lanelet_type={LaneletType.URBAN},
        )
        for k, d in enumerate(offsets)
    ]


def state_at(line: np.ndarray, s: float, d: float = 0.0) -> tuple[float, float, float]:
    """(x, y, psi) ``s`` metres along the centreline, ``d`` to its left."""
    seg = np.hypot(*np.diff(line[:, :2], axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    i = min(int(np.searchsorted(cum, s, side="right")) - 1, len(seg) - 1)
    f = (s - cum[i]) / seg[i]
    x, y = line[i, :2] + f * (line[i + 1, :2] - line[i, :2])
    psi = math.atan2(*(line[i + 1, 1::-1] - line[i, 1::-1]))
    return x - d * math.sin(psi), y + d * math.cos(psi), psi


# ---------------------------------------------------------------------------------------------
# CommonRoad objects


def parked(scenario: CRScenario, x: float, y: float, psi: float) -> None:
    """A parked car, 4.5 x 2 m, centred on (x, y)."""
    scenario.add_objects(
        StaticObstacle(
            scenario.generate_object_id(),
            ObstacleType.PARKED_VEHICLE,
            RectObstacleShape(width=2.0, length=4.5),
            InitialState(time_step=0, position=np.array([x, y]), orientation=psi),
        )
    )


def problem(start: tuple[float, float, float], speed: float, goal: tuple[float, float, float],
            width: float = LANE) -> PlanningProblem:  # fmt: skip
    """Start at the front axle point ``start`` (x, y, psi), CommonRoad's point 1.4 m behind
    it; the goal a lane-wide rectangle 10 m long at ``goal``, its orientation +-0.3 rad."""
    x, y, psi = start
    initial = InitialState(
        time_step=0,
        position=np.array([x - BODY_TO_AXLE * math.cos(psi), y - BODY_TO_AXLE * math.sin(psi)]),
        orientation=psi, velocity=speed, acceleration=0.0, yaw_rate=0.0, slip_angle=0.0,
    )  # fmt: skip
    gx, gy, gpsi = goal
    region = RectOccupancy(rect_center=shapely.Point(gx, gy), width=width, length=10.0,
                           orientation=gpsi)  # fmt: skip
    interval = AngleInterval(gpsi - 0.3, gpsi + 0.3)
    state = CustomState(time_step=Interval(50, 300), position=region, orientation=interval)
    return PlanningProblem(1, initial, GoalRegion([state]))


def new(name: str) -> CRScenario:
    return CRScenario(0.1, ScenarioID(map_name=name, map_id=1))


# ---------------------------------------------------------------------------------------------
# The roads


def _three_lane(name: str, car: tuple[float, float] | None, speed: float, length: float):
    scenario = new(name)
    line = centreline(0.0, 0.0, 0.0, [("S", length, 0.0)])
    scenario.add_objects(lanes(line, [-1.75, -1.75 + LANE, -1.75 + 2 * LANE], 1))
    if car is not None:
        parked(scenario, *car, 0.0)
    return scenario, problem((16.7, 0.0, 0.0), speed, (length - 20.0, 0.0, 0.0))


def straight3_parked_next():
    """roads-notes: the car at x 27.75-32.25, y 2.5-4.5, the truck at (16.7, 0) at 22 m/s."""
    return _three_lane("Straight3Next", (30.0, 3.5), 22.0, 120.0)


def straight3_parked_own():
    return _three_lane("Straight3Own", (61.7, 0.0), 22.0, 160.0)


def highway():
    return _three_lane("Highway", None, 28.0, 260.0)


def curve2():
    scenario = new("Curve2")
    line = centreline(0.0, 0.0, 0.0, [("S", 30.0, 0.0), ("A", 120.0, math.radians(60.0)),
                                      ("S", 40.0, 0.0)])  # fmt: skip
    scenario.add_objects(lanes(line, [-LANE, 0.0], 1))
    end = state_at(line, 30.0 + 120.0 * math.radians(60.0) + 25.0, -1.75)
    return scenario, problem(state_at(line, 10.0, -1.75), 15.0, end)


def urban_grid(name: str = "UrbanGrid", speed: float = 10.5):
    """Road centre radius 9.5 m at both corners (kerb 6 m, road 7 m)."""
    scenario = new(name)
    r = 6.0 + LANE
    line = centreline(0.0, 0.0, 0.0, [("S", 40.0, 0.0), ("A", r, math.pi / 2), ("S", 40.0, 0.0),
                                      ("A", r, -math.pi / 2), ("S", 50.0, 0.0)])  # fmt: skip
    scenario.add_objects(lanes(line, [-LANE, 0.0], 1))
    total = 40.0 + 40.0 + 50.0 + math.pi * r
    end = state_at(line, total - 15.0, -1.75)
    return scenario, problem(state_at(line, 10.0, -1.75), speed, end)


ARM = 50.0  # [m] each road of the intersection reaches this far from its centre
KERB = 5.0  # [m] kerb radius at the intersection's corners


def _intersection(name: str, kerb: float = KERB, lane: float = LANE) -> CRScenario:
    """Two roads of two ``lane``-wide lanes crossing at the origin, each two lanes through it,
    and the four corners rounded by a right-turn lanelet each (kerb radius ``kerb``)."""
    scenario = new(name)
    ids = iter(range(1, 100))
    for k in range(4):
        psi = k * math.pi / 2
        c, s = math.cos(psi), math.sin(psi)
        line = centreline(-ARM * c, -ARM * s, psi, [("S", 2 * ARM, 0.0)])
        scenario.add_objects(lanes(line, [-lane], next(ids), lane))
        # the right turn from the lane heading psi: from (lane + kerb) before the centre
        h = lane + kerb
        x0, y0 = -h * c + 0.5 * lane * s, -h * s - 0.5 * lane * c  # the lane's centre
        turn = centreline(x0 - 0.5 * lane * s, y0 + 0.5 * lane * c, psi,
                          [("A", kerb + lane, -math.pi / 2)])  # fmt: skip
        scenario.add_objects(lanes(turn, [-lane], next(ids), lane))
    return scenario


def _turn(name: str, goal: tuple[float, float, float], speed: float = 7.0,
          kerb: float = KERB, lane: float = LANE, before: float = 30.0):  # fmt: skip
    """The intersection, the truck from the south ``before`` m from its centre in the right
    lane; the goal 3.5 m wide (half of it the tolerance) whatever the lanes."""
    scenario = _intersection(name, kerb, lane)
    start = (0.5 * lane, -before, math.pi / 2)
    return scenario, problem(start, speed, goal)


def right_turn(name: str = "RightTurn", speed: float = 7.0):
    return _turn(name, (30.0, -0.5 * LANE, 0.0), speed)


def left_turn(name: str = "LeftTurn", speed: float = 7.0):
    return _turn(name, (-30.0, 0.5 * LANE, math.pi), speed)


SLOW = 4.0  # [m/s] the start speed of the turns at low speed


def urban_grid_slow():
    return urban_grid("UrbanGridSlow", SLOW)


def right_turn_slow():
    return right_turn("RightTurnSlow", SLOW)


def left_turn_slow():
    return left_turn("LeftTurnSlow", SLOW)


def staggered():
    scenario = new("Staggered")
    line = centreline(0.0, 0.0, 0.0, [("S", 150.0, 0.0)])
    scenario.add_objects(lanes(line, [0.0, LANE], 1))
    parked(scenario, 51.4, 1.2, 0.0)  # at the right kerb (y 0.2-2.2)
    parked(scenario, 76.4, 5.8, 0.0)  # at the left kerb (y 4.8-6.8)
    return scenario, problem((11.4, 1.75, 0.0), 10.0, (130.0, 1.75, 0.0))


ROADS: dict[str, Callable[[], tuple[CRScenario, PlanningProblem]]] = {
    f.__name__: f
    for f in (
        straight3_parked_next,
        straight3_parked_own,
        curve2,
        urban_grid,
        right_turn,
        left_turn,
        highway,
        staggered,
        urban_grid_slow,
        right_turn_slow,
        left_turn_slow,
    )
}


def _variant(
    side: str, kerb: float, lane: float
) -> Callable[[], tuple[CRScenario, PlanningProblem]]:
    """The turn to ``side`` at an intersection of another kerb radius or lane width, the
    truck 40 m before its centre at 7 m/s, the goal 35 m down the cross road."""
    goal = (35.0, -0.5 * lane, 0.0) if side == "right" else (-35.0, 0.5 * lane, math.pi)

    def road() -> tuple[CRScenario, PlanningProblem]:
        return _turn(f"{side.title()}Turn", goal, 7.0, kerb, lane, before=40.0)

    road.__name__ = f"{side}_turn_kerb{kerb:g}_lane{lane:g}"
    return road


# Intersections not tuned for: kerb radius 3 and 8 m with 3.5 m lanes, lanes 3.25 and 4 m with
# the 5 m kerb (``--set intersections``).
INTERSECTIONS = {
    f.__name__: f
    for f in (
        _variant(side, kerb, lane)
        for kerb, lane in ((3.0, LANE), (8.0, LANE), (KERB, 3.25), (KERB, 4.0))
        for side in ("right", "left")
    )
}
SETS = {"roads": ROADS, "intersections": INTERSECTIONS}
EVERY_ROAD = {**ROADS, **INTERSECTIONS}


def write(name: str, folder: Path) -> Path:
    """The road ``name`` as CommonRoad XML in ``folder`` (commonroad-io's writer)."""
    scenario, pp = EVERY_ROAD[name]()
    path = folder / f"{name}.xml"
    CommonRoadFileWriter(scenario, PlanningProblemSet([pp]), author="bench", affiliation="agv-mpc",
                         source="bench/roads.py", tags=set(),
                         file_format=FileFormat.XML).write_to_file(
        str(path), OverwriteExistingFile.ALWAYS)  # fmt: skip
    return path


def convert(name: str, folder: Path) -> Path:
    """Write the road's XML and convert it as ``agv import commonroad`` does; the .toml path."""
    out = folder / f"{name}.toml"
    convert_file(write(name, folder), out)
    return out


def with_settings(scenario: Scenario, planner: Overrides, source: str) -> Scenario:
    """``scenario`` with these ``[planner]`` settings added, checked as a file's would be."""
    if not planner:
        return scenario
    return parse(dumps(scenario.with_planner(**dict(planner))), source)


def run(
    name: str,
    mode: str,
    folder: str | None = None,
    speed: float | None = None,
    planner: Overrides = (),
) -> dict[str, object]:
    """One closed-loop run of the converted road (from ``speed`` instead of its own start
    speed, if given, with the ``planner`` settings added); its outcome and a few summary
    numbers. The files go to ``folder``, in a folder of its own per speed (parallel runs of one
    road share no file)."""
    label = name if speed is None else f"{name}@{speed:g}"
    with tempfile.TemporaryDirectory() as tmp:
        where = Path(folder or tmp) / ("" if speed is None else label)
        where.mkdir(parents=True, exist_ok=True)
        toml = convert(name, where)
        scenario = with_settings(load(toml), planner, str(toml))
        if speed is not None:
            scenario = replace(scenario, start=replace(scenario.start, speed=speed))
        s = Simulation(scenario, mode).run()
    keys = ("outcome", "time_to_goal_s", "fallbacks", "replans", "min_clearance_m",
            "min_speed_mps")  # fmt: skip
    return {"road": label, "mode": mode, **{k: s.get(k) for k in keys}}


def _num(value: object, fmt: str) -> str:
    return "-" if value is None else format(value, fmt)


def table(rows: list[dict[str, object]]) -> str:
    """Markdown table: road, mode, outcome, time to goal, fallbacks / replans, min clearance."""
    lines = [
        "| road | mode | outcome | time [s] | fallbacks / replans | min clearance [m] |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['road']} | {r['mode']} | {r['outcome']} | {_num(r['time_to_goal_s'], '.2f')} |"
            f" {r['fallbacks']} / {r['replans']} | {_num(r['min_clearance_m'], '.2f')} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", choices=list(SETS), default="roads",
                        help="the roads or the intersections of other geometry")  # fmt: skip
    parser.add_argument("--roads", nargs="+", choices=list(EVERY_ROAD),
                        help="these of either set instead")  # fmt: skip
    parser.add_argument("--modes", nargs="+", default=["variable", "constant"])
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument(
        "--speeds",
        nargs="+",
        type=float,
        help="start speeds [m/s] to run each road from instead of its own",
    )
    parser.add_argument(
        "--planner",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a [planner] setting added to every converted road (docs/scenarios.md); repeatable",
    )
    parser.add_argument("--out", type=Path, help="keep the XML and .toml files here")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    for v in args.speeds or ():
        if not 0.0 < v <= LIMITS.speed:
            parser.error(f"--speeds: {v:g} m/s is not within (0, {LIMITS.speed:g}] m/s")
    try:
        planner = parse_overrides(args.planner)
        with_settings(Scenario("probe", Start(0.0, 0.0, 90.0, 10.0), Goal(0.0, 100.0)), planner,
                      "--planner")  # fmt: skip
    except (ArgumentError, ScenarioError) as exc:
        parser.error(str(exc))
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
    folder = args.out and str(args.out)
    speeds = args.speeds or [None]
    roads = args.roads or list(SETS[args.set])
    cases = [(r, m, folder, v, planner) for r in roads for v in speeds for m in args.modes]
    run_cases(run, cases, args.workers, table, args.json)


if __name__ == "__main__":
    main()
