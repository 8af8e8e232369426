"""``agv import commonroad``: small CommonRoad scenarios built with commonroad-io's own API,
written with its file writer, converted by the real command and checked by hand."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Polygon, box

pytest.importorskip("commonroad")

from commonroad.common.common_lanelet import LaneletType
from commonroad.common.file_writer import CommonRoadFileWriter
from commonroad.common.util import AngleInterval, FileFormat, Interval
from commonroad.common.writer.file_writer_interface import OverwriteExistingFile
from commonroad.geometry.obstacle_shapes.circle_obstacle_shape import (
    CircleObstacleShape,
)
from commonroad.geometry.obstacle_shapes.rect_obstacle_shape import (
    RectObstacleShape,
)
from commonroad.geometry.occupancy.rect_occupancy import RectOccupancy
from commonroad.planning.goal import GoalRegion
from commonroad.planning.planning_problem import (
    PlanningProblem,
    PlanningProblemSet,
)
from commonroad.prediction.prediction import TrajectoryPrediction
from commonroad.scenario.lanelet import Lanelet
from commonroad.scenario.obstacle import DynamicObstacle, ObstacleType, StaticObstacle
from commonroad.scenario.scenario import Scenario as CRScenario
from commonroad.scenario.scenario import ScenarioID
from commonroad.scenario.state import CustomState, InitialState, KSState
from commonroad.scenario.trajectory import Trajectory

from agv_core.sim.closed_loop import Simulation
from agv_core.sim.scenario import load, save
from tests.cli import AGV, agv, refusal

LENGTH = 200.0  # m, the road runs from x = 0 to x = 200
LANE = 3.5  # m, two lanes: y in [0, 3.5] (the truck's) and [3.5, 7]
ROAD = box(0.0, 0.0, LENGTH, 2 * LANE)
FRONT_AXLE_AHEAD = (
    1.4  # m: 4.6 m body centred on CommonRoad's point, front axle 0.9 m from the nose
)


def _lanelet(lanelet_id: int, y0: float, **relations) -> Lanelet:
    xs = np.linspace(0.0, LENGTH, 9)

    def line(y: float) -> np.ndarray:
        return np.column_stack([xs, np.full_like(xs, y)])

    return Lanelet(
        line(y0 + LANE),
        line(y0 + LANE / 2),
        line(y0),
        lanelet_id,
        lanelet_type={LaneletType.URBAN},
        **relations,
    )


def _road(name: str) -> CRScenario:
    scenario = CRScenario(0.1, ScenarioID(map_name=name, map_id=1))
    scenario.add_objects(
        [
            _lanelet(1, 0.0, adjacent_left=2, adjacent_left_same_direction=True),
            _lanelet(2, LANE, adjacent_right=1, adjacent_right_same_direction=True),
        ]
    )
    return scenario


def _initial(x: float, y: float, orientation: float, velocity: float) -> InitialState:
    return InitialState(
        time_step=0,
        position=np.array([x, y]),
        orientation=orientation,
        velocity=velocity,
        acceleration=0.0,
        yaw_rate=0.0,
        slip_angle=0.0,
    )


def _rect_goal(x: float, y: float) -> GoalRegion:
    return GoalRegion(
        [
            CustomState(
                time_step=Interval(50, 150),
                position=RectOccupancy(
                    rect_center=shapely.Point(x, y), width=LANE, length=10.0, orientation=0.0
                ),
                orientation=AngleInterval(-0.2, 0.2),
            )
        ]
    )


def _write(path: Path, scenario: CRScenario, problems: list[PlanningProblem]) -> Path:
    writer = CommonRoadFileWriter(
        scenario,
        PlanningProblemSet(problems),
        author="tests",
        affiliation="agv-mpc",
        source="hand-made",
        tags=set(),
        file_format=FileFormat.XML,
    )
    writer.write_to_file(str(path), OverwriteExistingFile.ALWAYS)
    return path


def _straight(tmp_path: Path, speed: float = 15.0) -> Path:
    """Two lanes, a parked car (rectangle) and a bollard (circle) in the left lane."""
    scenario = _road("Straight")
    scenario.add_objects(
        StaticObstacle(
            scenario.generate_object_id(),
            ObstacleType.PARKED_VEHICLE,
            RectObstacleShape(width=2.0, length=4.5),
            InitialState(time_step=0, position=np.array([80.0, 5.25]), orientation=0.0),
        )
    )
    scenario.add_objects(
        StaticObstacle(
            scenario.generate_object_id(),
            ObstacleType.PILLAR,
            CircleObstacleShape(radius=0.5),
            InitialState(time_step=0, position=np.array([120.0, 5.25]), orientation=0.0),
        )
    )
    problem = PlanningProblem(100, _initial(10.0, 1.75, 0.0, speed), _rect_goal(150.0, 1.75))
    return _write(tmp_path / "straight.xml", scenario, [problem])


def _convert(xml: Path, out: Path, *extra: str) -> subprocess.CompletedProcess:
    return agv("import", "commonroad", str(xml), "--out", str(out), *extra)


def _polygons(scenario) -> list[Polygon]:
    return [o.polygon() for o in scenario.obstacles if o.vertices is not None]


def test_straight_road_maps_start_goal_obstacles_and_road_edges(tmp_path):
    out = tmp_path / "straight.toml"
    result = _convert(_straight(tmp_path), out)
    assert result.returncode == 0, result.stderr
    text = out.read_text(encoding="utf-8")
    assert text.startswith("# Converted by `agv import commonroad`")
    comment = " ".join(line[2:] for line in text.splitlines() if line.startswith("#"))
    assert "straight.xml" in comment and "planning problem 100" in comment
    assert "front axle centre" in comment and "1.4 m ahead" in comment
    s = load(out)
    # start: CommonRoad's point is the body centre, the front axle 1.4 m ahead of it
    assert (s.start.x, s.start.y) == pytest.approx((10.0 + FRONT_AXLE_AHEAD, 1.75))
    assert s.start.heading_deg == pytest.approx(0.0)
    assert s.start.speed == pytest.approx(15.0)
    # goal: the rectangle's centre, half its shorter side, the middle of the orientation interval
    assert (s.goal.x, s.goal.y) == pytest.approx((150.0, 1.75))
    assert s.goal.tolerance == pytest.approx(LANE / 2)
    assert s.goal.approach_deg == pytest.approx(0.0)
    assert s.max_time == pytest.approx(60.0)
    # the parked car and the bollard, last, as written
    circles = [o for o in s.obstacles if o.radius is not None]
    assert [(o.center, o.radius) for o in circles] == [((120.0, 5.25), 0.5)]
    car = box(80.0 - 2.25, 5.25 - 1.0, 80.0 + 2.25, 5.25 + 1.0)
    on_road = ROAD.buffer(-0.01)
    cars = [p for p in _polygons(s) if p.intersects(on_road)]
    assert len(cars) == 1 and cars[0].hausdorff_distance(car) < 1e-3
    # the road boundary: strips outside the road, starting within 4 cm of its edge, 0.3 m wide
    strips = [p for p in _polygons(s) if not p.intersects(on_road)]
    assert len(strips) == len(s.obstacles) - 2 >= 4
    outer = ROAD.buffer(0.04 + 0.3 + 1e-3, join_style="mitre")
    for p in strips:
        assert p.intersection(ROAD).area < 1e-6
        assert p.distance(ROAD) <= 0.04
        assert outer.contains(p)
        assert len(p.exterior.coords) - 1 <= 1000
    # ... covering both edges of the road and both of its ends
    cover = shapely.union_all(strips)
    for edge in (
        LineString([(0.0, -0.15), (LENGTH, -0.15)]),
        LineString([(0.0, 2 * LANE + 0.15), (LENGTH, 2 * LANE + 0.15)]),
        LineString([(-0.15, 0.0), (-0.15, 2 * LANE)]),
        LineString([(LENGTH + 0.15, 0.0), (LENGTH + 0.15, 2 * LANE)]),
    ):
        assert edge.difference(cover).length < 1e-6, edge
    assert s.start_blockers() == ()
    assert result.stdout.startswith(f"{out}: ")


def test_goal_given_only_in_time_lies_along_the_start_lane(tmp_path):
    scenario = _road("TimeGoal")
    goal = GoalRegion([CustomState(time_step=Interval(40, 60))])
    problem = PlanningProblem(7, _initial(10.0, 1.75, 0.0, 10.0), goal)
    xml = _write(tmp_path / "time_goal.xml", scenario, [problem])
    out = tmp_path / "time_goal.toml"
    result = _convert(xml, out)
    assert result.returncode == 0, result.stderr
    s = load(out)
    # 10 m/s for 5 s (time step 50 of 0.1 s) ahead of the front axle, on the lane's centre line
    assert (s.goal.x, s.goal.y) == pytest.approx((10.0 + FRONT_AXLE_AHEAD + 50.0, 1.75))
    assert s.goal.approach_deg == pytest.approx(0.0)
    assert s.goal.tolerance == pytest.approx(LANE / 2)
    comment = " ".join(line[2:] for line in out.read_text().splitlines() if line[:1] == "#")
    assert "given only in time" in comment and "lanelets 1" in comment
    assert all(o.vertices is not None for o in s.obstacles)  # only the road's strips


def _car(x: float, y: float, theta: float, speed: float | None) -> InitialState:
    """A dynamic obstacle's initial state; ``speed=None`` leaves the velocity out."""
    if speed is None:
        return InitialState(time_step=0, position=np.array([x, y]), orientation=theta)
    return _initial(x, y, theta, speed)


def _dynamic(tmp_path: Path, initial: InitialState, lanes: int = 2) -> tuple[Path, int]:
    """``lanes`` lanes (the truck in the first), one car with ``initial`` and a trajectory."""
    scenario = CRScenario(0.1, ScenarioID(map_name="Dynamic", map_id=1))
    scenario.add_objects([_lanelet(k + 1, k * LANE) for k in range(lanes)])
    x, y = initial.position
    states = [
        KSState(
            time_step=k,
            position=np.array([x + 0.5 * k, y]),
            orientation=0.0,
            velocity=5.0,
            steering_angle=0.0,
        )
        for k in range(1, 11)
    ]
    shape = RectObstacleShape(width=1.8, length=4.5)
    car = scenario.generate_object_id()
    scenario.add_objects(
        DynamicObstacle(
            car,
            ObstacleType.CAR,
            shape,
            initial,
            TrajectoryPrediction(Trajectory(1, states), shape),
        )
    )
    problem = PlanningProblem(100, _initial(10.0, 1.75, 0.0, 5.0), _rect_goal(150.0, 1.75))
    return _write(tmp_path / "dynamic.xml", scenario, [problem]), car


def _comment(path: Path) -> str:
    return " ".join(line[2:] for line in path.read_text().splitlines() if line[:1] == "#")


def _rectangle(x: float, y: float, theta: float) -> Polygon:
    """The 4.5 x 1.8 m car centred on (x, y), its length along ``theta``."""
    c, si = math.cos(theta), math.sin(theta)
    return Polygon(
        [
            (x + c * a - si * b, y + si * a + c * b)
            for a, b in ((2.25, 0.9), (-2.25, 0.9), (-2.25, -0.9), (2.25, -0.9))
        ]
    )


def _on_road(scenario, road: Polygon = ROAD) -> list:
    return [o for o in scenario.obstacles if o.polygon().intersects(road.buffer(-0.01))]


# A car at 5 m/s along 30 deg; commonroad-io's writer keeps 4 decimals of an angle (cut)
THETA = math.radians(30.0)
THETA_WRITTEN = 0.5235  # rad
VX, VY = 5.0 * math.cos(THETA_WRITTEN), 5.0 * math.sin(THETA_WRITTEN)  # 4.33036, 2.49957 m/s


def test_dynamic_obstacle_moves_at_its_initial_velocity(tmp_path):
    theta = THETA
    xml, car = _dynamic(tmp_path, _car(40.0, 5.25, theta, 5.0), lanes=6)
    assert f"<exact>{THETA_WRITTEN}</exact>" in xml.read_text()
    out = tmp_path / "dynamic.toml"
    result = _convert(xml, out)
    assert result.returncode == 0, result.stderr
    s = load(out)
    road = box(0.0, 0.0, LENGTH, 6 * LANE)
    [obstacle] = _on_road(s, road)
    # (5 cos 30, 5 sin 30) = (4.3301, 2.5); of the angle written, to 1e-4 m/s
    assert obstacle.velocity == pytest.approx((VX, VY), abs=0.5e-4 + 1e-12)
    assert obstacle.velocity == pytest.approx((4.3301, 2.5), abs=5e-4)
    assert obstacle.polygon().hausdorff_distance(_rectangle(40.0, 5.25, theta)) < 1e-3
    assert sum(o.moving for o in s.obstacles) == 1  # the road's strips stand
    assert f"[{s.obstacles.index(obstacle)}] dynamic obstacle {car}" in _comment(out)
    assert "each moving at its initial velocity" in _comment(out)
    assert "frozen" not in _comment(out) and "cannot move" not in _comment(out)
    assert "1 dynamic (1 moving)" in result.stdout
    # the world moves it by velocity x t
    i = s.obstacles.index(obstacle)
    moved = s.world().at(2.0).obstacles[i]
    assert moved.hausdorff_distance(_rectangle(40.0 + 2 * VX, 5.25 + 2 * VY, theta)) < 1e-3


def test_a_converted_moving_obstacle_moves_in_the_closed_loop(tmp_path):
    """The truck drives its lane at 5 m/s; the car ahead drives off up-right and the LIDAR sees
    it where it is at each scan, not where it started."""
    theta = THETA
    xml, _ = _dynamic(tmp_path, _car(40.0, 5.25, theta, 5.0), lanes=6)
    out = tmp_path / "dynamic.toml"
    assert _convert(xml, out).returncode == 0
    scenario = replace(load(out), max_time=3.0)
    frames = []
    Simulation(scenario, "variable").run(progress=frames.append)
    assert frames and frames[-1].t_start >= 1.5
    start = _rectangle(40.0, 5.25, theta)
    for frame in frames[1:]:
        t = frame.t_start
        now = _rectangle(40.0 + VX * t, 5.25 + VY * t, theta)
        scan = frame.scan
        xy = np.column_stack(
            [scan.x + scan.ranges * np.cos(scan.angles), scan.y + scan.ranges * np.sin(scan.angles)]
        )[scan.hit]
        points = shapely.points(xy)
        on_car = points[shapely.distance(now.buffer(0.5), points) == 0.0]
        assert len(on_car) >= 3, t
        assert np.max(shapely.distance(now.exterior, on_car)) < 0.01, t
        if t >= 1.5:  # 5 t m along, its 4.5 m length well clear of where it started
            assert np.min(shapely.distance(start, on_car)) > 5.0 * t - 4.5 - 0.01, t


def test_frozen_keeps_dynamic_obstacles_standing(tmp_path):
    xml, _ = _dynamic(tmp_path, _car(60.0, 5.25, 0.1, 12.0))
    out = tmp_path / "frozen.toml"
    result = _convert(xml, out, "--frozen")
    assert result.returncode == 0, result.stderr
    s = load(out)
    [obstacle] = _on_road(s)
    assert obstacle.velocity == (0.0, 0.0)
    assert obstacle.polygon().hausdorff_distance(_rectangle(60.0, 5.25, 0.1)) < 1e-3
    body = [line for line in out.read_text().splitlines() if not line.startswith("#")]
    assert not any("velocity" in line for line in body)
    assert "1 dynamic obstacles standing at their initial state (--frozen" in _comment(out)
    assert "1 dynamic frozen" in result.stdout


def _drop_from_dynamic_initial_states(xml: Path, tag: str) -> None:
    """Remove ``<tag>`` from every ``<dynamicObstacle>``'s ``<initialState>`` in the file."""
    tree = ElementTree.parse(xml)
    for obstacle in tree.getroot().iter("dynamicObstacle"):
        state = obstacle.find("initialState")
        for element in state.findall(tag):
            state.remove(element)
    tree.write(xml, encoding="utf-8", xml_declaration=True)


@pytest.mark.parametrize("missing", ["velocity", "orientation"])
def test_a_dynamic_obstacle_without_initial_velocity_or_orientation_stands(tmp_path, missing):
    """The file reader fills either in with 0: a car at 8 m/s without an orientation would
    otherwise be sent along +x."""
    xml, car = _dynamic(tmp_path, _car(60.0, 5.25, 0.5, 8.0))
    _drop_from_dynamic_initial_states(xml, missing)
    out = tmp_path / "standing.toml"
    result = _convert(xml, out)
    assert result.returncode == 0, result.stderr
    [obstacle] = _on_road(load(out))
    assert obstacle.velocity == (0.0, 0.0)
    assert f"1 of them ({car}) have no initial velocity or orientation" in _comment(out)
    assert "1 dynamic (0 moving)" in result.stdout


def test_a_dynamic_obstacle_faster_than_the_limit_is_refused(tmp_path, sentinel):
    xml, car = _dynamic(tmp_path, _car(60.0, 5.25, 0.0, 60.0))
    line = refusal(_convert(xml, sentinel))
    assert f"planning problem 100: dynamic obstacle {car}: " in line
    assert "initial speed 60 m/s" in line and "50 m/s" in line
    assert _unchanged(sentinel)


def test_ring_road_has_strips_on_both_sides_and_a_time_goal_past_lanelet_ends(tmp_path):
    """A ring of 8 lanelets, 7 m wide: the road has a hole; the goal follows the successors."""
    radius, width, n = 60.0, 7.0, 8
    scenario = CRScenario(0.1, ScenarioID(map_name="Ring", map_id=1))
    for k in range(n):
        a = np.linspace(2 * np.pi * k / n, 2 * np.pi * (k + 1) / n, 20)

        def arc(r: float, a=a) -> np.ndarray:
            return np.column_stack([r * np.cos(a), r * np.sin(a)])

        scenario.add_objects(
            Lanelet(
                arc(radius + width / 2),
                arc(radius),
                arc(radius - width / 2),
                k + 1,
                predecessor=[(k - 1) % n + 1],
                successor=[(k + 1) % n + 1],
                lanelet_type={LaneletType.URBAN},
            )
        )
    goal = GoalRegion([CustomState(time_step=Interval(100, 200))])
    problem = PlanningProblem(1, _initial(radius, 0.0, math.pi / 2, 12.0), goal)
    xml = _write(tmp_path / "ring.xml", scenario, [problem])
    out = tmp_path / "ring.toml"
    assert _convert(xml, out).returncode == 0
    s = load(out)
    assert (s.start.x, s.start.y) == pytest.approx((radius, FRONT_AXLE_AHEAD), abs=1e-3)
    # 12 m/s for 15 s: 180 m along the centre line from the front axle, past 3 lanelet ends
    angle = math.atan2(FRONT_AXLE_AHEAD, radius) + 180.0 / radius
    expected = (radius * math.cos(angle), radius * math.sin(angle))
    assert (s.goal.x, s.goal.y) == pytest.approx(expected, abs=0.1)
    assert s.goal.approach_deg == pytest.approx(math.degrees(angle) + 90.0 - 360.0, abs=1.5)
    assert s.goal.tolerance == pytest.approx(width / 2, abs=0.01)
    cover = shapely.union_all(_polygons(s))
    for r in (radius + width / 2 + 0.15, radius - width / 2 - 0.15):
        assert shapely.Point(0.0, 0.0).buffer(r, 64).exterior.difference(cover).length < 1e-6
    lanes = shapely.union_all(
        [la.polygon.shapely_object for la in scenario.lanelet_network.lanelets]
    )
    assert max(p.intersection(lanes).area for p in _polygons(s)) < 1e-6


def test_problem_picks_one_of_several(tmp_path):
    scenario = _road("Two")
    problems = [
        PlanningProblem(3, _initial(10.0, 1.75, 0.0, 10.0), _rect_goal(150.0, 1.75)),
        PlanningProblem(9, _initial(20.0, 5.25, 0.0, 5.0), _rect_goal(120.0, 5.25)),
    ]
    xml = _write(tmp_path / "two.xml", scenario, problems)
    first, second = tmp_path / "first.toml", tmp_path / "second.toml"
    assert _convert(xml, first).returncode == 0
    assert _convert(xml, second, "--problem", "9").returncode == 0
    assert load(first).start.speed == pytest.approx(10.0)  # default: the lowest id
    s = load(second)
    assert (s.start.x, s.start.y, s.start.speed) == pytest.approx((21.4, 5.25, 5.0))
    assert (s.goal.x, s.goal.y) == pytest.approx((120.0, 5.25))
    assert s.name == "ZAM_Two-1 problem 9"


def test_a_converted_empty_road_simulates(tmp_path):
    scenario = _road("Empty")
    problem = PlanningProblem(1, _initial(10.0, 1.75, 0.0, 10.0), _rect_goal(150.0, 1.75))
    xml = _write(tmp_path / "empty.xml", scenario, [problem])
    out = tmp_path / "empty.toml"
    assert _convert(xml, out).returncode == 0
    short = tmp_path / "empty_3s.toml"
    save(replace(load(out), max_time=3.0), short)
    run = agv("simulate", str(short), "--mode", "variable", "--out", str(tmp_path / "o"), "--quiet")
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "o" / "variable" / "summary.json").is_file()


# ---------------------------------------------------------------------------------------------
# Refusals: exit 2, one line, nothing written


@pytest.fixture
def sentinel(tmp_path) -> Path:
    """An --out file that a refused conversion must leave as it was."""
    path = tmp_path / "out.toml"
    path.write_text("# not replaced\n")
    return path


def _unchanged(path: Path) -> bool:
    others = [p.name for p in path.parent.iterdir() if p.name.startswith(f".{path.name}.")]
    return path.read_text() == "# not replaced\n" and not others


def test_missing_file_is_refused(tmp_path, sentinel):
    line = refusal(_convert(tmp_path / "nowhere.xml", sentinel))
    assert line.startswith("agv import commonroad: ") and "no such file" in line
    assert _unchanged(sentinel)


@pytest.mark.parametrize(
    "text, says",
    [
        ("this is not xml <", "not XML"),
        ("<?xml version='1.0'?><osm version='0.6'/>", "root element is <osm>"),
    ],
)
def test_a_file_that_is_not_commonroad_xml_is_refused(tmp_path, sentinel, text, says):
    xml = tmp_path / "other.xml"
    xml.write_text(text)
    line = refusal(_convert(xml, sentinel))
    assert "not CommonRoad XML" in line and says in line
    assert _unchanged(sentinel)


def test_unknown_problem_id_is_refused(tmp_path, sentinel):
    line = refusal(_convert(_straight(tmp_path), sentinel, "--problem", "7"))
    assert "no planning problem 7 (it has: 100)" in line
    assert _unchanged(sentinel)


def test_a_conversion_outside_the_limits_is_refused(tmp_path, sentinel):
    line = refusal(_convert(_straight(tmp_path, speed=30.0), sentinel))
    assert "planning problem 100" in line and "start.speed" in line and "29" in line
    assert _unchanged(sentinel)


def test_an_out_folder_that_does_not_exist_is_refused(tmp_path):
    out = tmp_path / "missing" / "out.toml"
    line = refusal(_convert(_straight(tmp_path), out))
    assert line.startswith(f"agv import commonroad: --out {out}: cannot write")
    assert not out.parent.exists()


def test_without_commonroad_io_the_command_says_how_to_install_it(tmp_path, sentinel):
    shadow = tmp_path / "shadow" / "commonroad"
    shadow.mkdir(parents=True)
    (shadow / "__init__.py").write_text("raise ImportError('hidden by the test')\n")
    env = {**os.environ, "PYTHONPATH": str(shadow.parent)}
    xml = _straight(tmp_path)
    result = subprocess.run(
        [AGV, "import", "commonroad", str(xml), "--out", str(sentinel)],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    line = refusal(result)
    assert "commonroad-io is not installed" in line and "pip install -e '.[commonroad]'" in line
    assert _unchanged(sentinel)


def test_start_up_does_not_import_the_converter_or_commonroad():
    code = (
        "import sys; from app.cli import build_parser; build_parser(); "
        "print(sorted(m for m in sys.modules if m.startswith(('commonroad', 'app.importers'))))"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"
