"""Converted roads in the closed loop: three-lane roads 10.5 m wide, one with a car parked in the
truck's own lane, one empty, built with commonroad-io's API, converted by ``agv import
commonroad`` and driven with variable speed (bench/roads.py, ``straight3_parked_own`` and
``highway`` from 14 m/s), and the right turn at an intersection."""

from __future__ import annotations

import importlib
import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import box

pytest.importorskip("commonroad")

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

from agv_core.sim.closed_loop import Simulation
from agv_core.sim.scenario import load
from tests.cli import agv

LANE = 3.5  # [m]
LENGTH = 160.0  # [m]
CAR = (61.7, 0.0)  # the parked car's centre, 4.5 x 2 m, in the truck's lane
START_X, GOAL_X = 16.7, 140.0  # the front axle's start and the goal, both on y = 0
SPEED = 22.0  # [m/s]


def _lane(lanelet_id: int, y0: float, length: float) -> Lanelet:
    xs = np.linspace(0.0, length, 9)
    line = lambda y: np.column_stack([xs, np.full_like(xs, y)])  # noqa: E731
    return Lanelet(line(y0 + LANE), line(y0 + LANE / 2), line(y0), lanelet_id,
                   lanelet_type={LaneletType.URBAN})  # fmt: skip


def _xml(path, car=CAR, length=LENGTH, goal_x=GOAL_X, speed=SPEED):
    scenario = CRScenario(0.1, ScenarioID(map_name="Straight3", map_id=1))
    scenario.add_objects([_lane(k + 1, -1.75 + k * LANE, length) for k in range(3)])
    if car is not None:
        scenario.add_objects(
            StaticObstacle(
                scenario.generate_object_id(),
                ObstacleType.PARKED_VEHICLE,
                RectObstacleShape(width=2.0, length=4.5),
                InitialState(time_step=0, position=np.array(car), orientation=0.0),
            )
        )
    initial = InitialState(
        time_step=0, position=np.array([START_X - 1.4, 0.0]), orientation=0.0, velocity=speed,
        acceleration=0.0, yaw_rate=0.0, slip_angle=0.0,
    )  # fmt: skip
    region = RectOccupancy(rect_center=shapely.Point(goal_x, 0.0), width=LANE, length=10.0,
                           orientation=0.0)  # fmt: skip
    reach = CustomState(time_step=Interval(50, 300), position=region,
                        orientation=AngleInterval(-0.3, 0.3))  # fmt: skip
    goal = GoalRegion([reach])
    CommonRoadFileWriter(
        scenario, PlanningProblemSet([PlanningProblem(1, initial, goal)]), author="tests",
        affiliation="agv-mpc", source="hand-made", tags=set(), file_format=FileFormat.XML,
    ).write_to_file(str(path), OverwriteExistingFile.ALWAYS)  # fmt: skip
    return path


def _converted_run(xml, out, setting: str):
    """``agv import commonroad`` on ``xml`` (the converted file's ``[planner] setting`` on)
    and a variable-speed run of it: its summary and the front axle's x and y."""
    result = agv("import", "commonroad", str(xml), "--out", str(out))
    assert result.returncode == 0, result.stderr
    scenario = load(out)
    assert dict(scenario.planner)[setting] > 0.0
    sim = Simulation(scenario, "variable")
    summary = sim.run()
    return summary, *(np.array(sim.trace.column(c)) for c in ("x", "y"))


def test_variable_speed_passes_a_car_parked_in_its_lane(tmp_path):
    out = tmp_path / "road.toml"
    result = agv("import", "commonroad", str(_xml(tmp_path / "road.xml")), "--out", str(out))
    assert result.returncode == 0, result.stderr
    sim = Simulation(load(out), "variable")
    summary = sim.run()
    assert summary["outcome"] == "reached"
    assert summary["min_clearance_m"] > 0.0
    # the car blocks the truck's lane from y = -1 to 1: the truck's front axle (its body
    # 2.2 m wide) went round it, more than 1 + 1.1 m off the lane's centre beside it
    x, y = (np.array(sim.trace.column(c)) for c in ("x", "y"))
    beside = np.abs(x - CAR[0]) <= 2.25
    assert beside.any() and np.min(np.abs(y[beside])) > 1.0 + 1.1
    # on the road: 10.5 m wide, y in [-1.75, 8.75]
    assert np.all((y > -1.75) & (y < 8.75))
    # no faster than the truck's U_max = 29 m/s over the 123.3 m from start to goal
    assert summary["time_to_goal_s"] >= math.hypot(GOAL_X - START_X, 0.0) / 29.0
    assert box(0.0, -1.75, LENGTH, 8.75).contains(shapely.Point(x[-1], y[-1]))


def test_variable_speed_keeps_to_the_goal_lane_on_an_empty_road(tmp_path):
    """The goal is the right lane's 3.5 x 10 m rectangle 20 m before the road's end (its
    tolerance 1.75 m). The margin (1.6 m) leaves the truck's own lane 0.15 m right of its
    centre, the two lanes to its left are free: without the final approach's weight the
    truck drifts into the next lane and passes the goal 2.0 m off its centre (docs/planner.md,
    "The final approach")."""
    xml = _xml(tmp_path / "highway.xml", car=None, length=260.0, goal_x=240.0, speed=14.0)
    summary, x, y = _converted_run(xml, tmp_path / "highway.toml", "w_I2_approach")
    assert summary["outcome"] == "reached"
    assert np.all((y > -1.75) & (y < 8.75))
    # in the goal's lane, y in [-1.75, 1.75], over the last 40 m before the goal
    final = (x >= 200.0) & (x <= 240.0)
    assert final.any() and np.all(np.abs(y[final]) <= LANE / 2)


@pytest.fixture
def bench_roads(monkeypatch):
    """bench/roads.py, whose road builders use commonroad-io's own API."""
    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parents[2] / "bench"))
    return importlib.import_module("roads")


def test_variable_speed_turns_right_at_an_intersection(tmp_path, bench_roads):
    """bench/roads.py's right turn: two 7 m roads crossing, kerbs of 5 m radius, the truck
    heading north in the right lane at 7 m/s, 22 m before the kerb's curve starts, the goal
    28 m down the cross road to the east. The kerb hides the cross road until the truck is
    nearly in the intersection. Without the converter's ``U_turn`` the run ends `stuck` north
    of the intersection (docs/benchmark.md, "Converted roads")."""
    xml = bench_roads.write("right_turn", tmp_path)
    summary, x, y = _converted_run(xml, tmp_path / "right_turn.toml", "U_turn")
    assert summary["outcome"] == "reached"
    assert summary["min_clearance_m"] > 0.0
    # the front axle on the roads: |x| < 3.5 up to the cross road, |y| < 3.5 along it, and
    # in the goal's lane, y in [-3.5, 0], over the last 5 m before the goal
    assert np.all((np.abs(x) < 3.5) | (np.abs(y) < 3.5))
    final = x >= 25.0
    assert final.any() and np.all((y[final] > -3.5) & (y[final] < 0.0))
