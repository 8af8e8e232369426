"""The real closed loop (14-DoF plant, LIDAR, regions, planner, driver) on the shipped fields."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from agv_core.regions import process
from agv_core.sensing import ObstacleSet, scan
from agv_core.sim.closed_loop import (
    STOPPED_SPEED,
    STUCK_TIME,
    Simulation,
    with_pocket,
    with_slower,
)
from agv_core.sim.scenario import load
from agv_core.sim.truck import vehicle_region_settings
from agv_core.vehicle.envelope import a_x_min
from agv_core.vehicle.params import VehicleParams
from tests.regions.fields import arc_wall, local_angle, to_world

FIELDS = Path(__file__).resolve().parents[2] / "assets" / "scenarios"


def run(name: str, mode: str) -> tuple[dict, Simulation]:
    sim = Simulation(load(FIELDS / f"{name}.toml"), mode)
    return sim.run(), sim


@pytest.fixture(scope="module")
def scenario_1():
    return {mode: run("paper_s1", mode) for mode in ("variable", "constant")}


def test_scenario_1_both_modes_reach_the_goal_safely(scenario_1):
    for summary, _ in scenario_1.values():
        assert summary["outcome"] == "reached"
        assert summary["min_clearance_m"] > 0.0
        assert summary["min_fz_n"] > 0.0


def test_scenario_1_variable_speed_is_at_least_5_percent_faster(scenario_1):
    variable = scenario_1["variable"][0]["time_to_goal_s"]
    constant = scenario_1["constant"][0]["time_to_goal_s"]
    assert variable <= 0.95 * constant


def test_scenario_1_constant_speed_stays_near_its_set_speed(scenario_1):
    _, sim = scenario_1["constant"]
    speed = sim.trace.column("U")
    assert np.max(np.abs(speed - sim.scenario.start.speed)) < 0.5


def test_the_dead_end_ends_in_an_outcome_without_hitting_the_wall():
    summary, sim = run("dead_end", "variable")
    assert summary["outcome"] == "stuck"
    assert summary["min_clearance_m"] > 1.0
    assert sim.trace.column("U")[-1] < 0.5
    # stuck only once it has stood, the planner falling back, for STUCK_TIME
    standing = round(STUCK_TIME / sim.planner.settings.t_exec)
    assert all(r.is_fallback for r in sim.trace.replans[-standing:])
    ends = [r.t + sim.planner.settings.t_exec for r in sim.trace.replans[-standing:]]
    assert np.all(np.interp(ends, sim.trace.column("t"), sim.trace.column("U")) < STOPPED_SPEED)


def _field(start_x: float, start_y: float) -> str:
    return f"""
[start]
x = {start_x}
y = {start_y}
heading_deg = 90.0
speed = 10.0
[goal]
x = 0.0
y = 200.0
approach_deg = 90.0
tolerance = 5.0
"""


def test_the_aim_point_lies_beyond_the_target_on_the_line_from_the_truck():
    from agv_core.sim.scenario import parse

    sim = Simulation(parse(_field(30.0, 0.0)), "variable")
    aim = np.array([sim.goal.x, sim.goal.y])
    truck, target = np.array([30.0, 0.0]), np.array([0.0, 200.0])
    # collinear with truck and target, one LIDAR range (100 m) beyond the target
    (ax, ay), (bx, by) = target - truck, aim - truck
    assert ax * by - ay * bx == pytest.approx(0.0, abs=1e-6)
    assert np.linalg.norm(aim - target) == pytest.approx(100.0)
    assert np.dot(aim - target, target - truck) > 0.0
    assert sim.goal.phi_g == pytest.approx(np.pi / 2)


def test_a_truck_past_the_target_aims_back_at_it():
    from agv_core.sim.scenario import parse

    sim = Simulation(parse(_field(20.0, 260.0)), "variable")
    assert (sim.goal.x, sim.goal.y) == pytest.approx((0.0, 200.0))


def test_the_processor_gets_the_numbers_of_the_truck_it_plans_for() -> None:
    weight = 3200.0 * 9.81
    v = replace(
        VehicleParams(),
        M=3200.0,
        F_zf0=0.52 * weight,
        F_zr0=0.48 * weight,
        J_max=4.0,
        width=2.4,
        L_f=1.6,
        delta_max_deg=28.0,
    )
    s = vehicle_region_settings(v)
    assert (s.truck_width, s.truck_length, s.wheelbase, s.delta_max_deg) == (
        2.4,
        v.length,
        pytest.approx(1.6 + v.L_r),
        28.0,
    )
    assert (s.F_zr0, s.F_z_threshold, s.K_zx, s.K_zyr, s.brake_jerk) == (
        0.48 * weight,  # the planning model's static rear load, Eq. 17-18
        v.F_z_threshold,
        v.K_zx,
        v.K_zyr,
        4.0,
    )
    assert s.F_zr0 > vehicle_region_settings(VehicleParams()).F_zr0  # heavier: more rear load
    fine = np.linspace(0.0, v.U_max, 5000)
    assert s.brake_decel == pytest.approx(float(np.max(-a_x_min(fine, v.envelope))), abs=1e-3)


def test_the_variable_speed_planner_is_also_offered_the_openings_it_must_slow_down_for():
    pose = (-240.0, 75.0, 0.4)
    # gaps 30 m ahead: straight ahead (-10..10 deg) and 60..80 deg to the left, which at
    # 20 m/s lies inside the 81 m turning circle and at 5 m/s does not
    walls = [arc_wall(30, 32, -100, -10), arc_wall(30, 32, 10, 60), arc_wall(30, 32, 80, 100)]
    s = scan(pose, to_world(walls, pose))

    def angle(region, q) -> float:
        return local_angle(region.sub_regions[q.opening].centroid, pose)

    def offered(goal_deg: float, cap: int = 3):
        a = pose[2] + np.deg2rad(goal_deg)
        goal = (pose[0] + 200.0 * np.cos(a), pose[1] + 200.0 * np.sin(a))
        regions = vehicle_region_settings(VehicleParams())
        fast = process(s, regions, goal=goal, speed=20.0)
        slow = process(s, regions, goal=goal, speed=5.0)
        assert [abs(angle(fast, q)) < 12.0 for q in fast.sequences] == [True]
        left = [q for q in slow.sequences if 58.0 < angle(slow, q) < 82.0]
        assert left and not fast.sub_regions[left[0].opening].feasible
        return fast, left[0], with_slower(fast, slow, cap)

    # The goal to the left: the gap the truck must slow down for is offered after its own.
    fast, left, region = offered(70.0)
    assert region.sequences == (*fast.sequences, left)
    assert region.sub_regions[left.opening].feasible
    assert offered(70.0, cap=1)[2].sequences == fast.sequences
    # The goal straight ahead: the slower gap points worse and is not worth a solve.
    fast, left, region = offered(0.0)
    assert region.sequences == fast.sequences
    assert not region.sub_regions[left.opening].feasible


def test_behind_the_first_gap_of_the_chicane_the_pocket_is_offered_first():
    """Scenario 2 at 9 s: the second wall is in range through the first gap and the second gap
    hides behind the first wall, so no sequence through the gap ends in an opening; the
    pocket between the walls is offered first, its end sub-region closed by the second wall."""
    scenario = load(FIELDS / "paper_s2.toml")
    pose = (404.6, 280.5, np.deg2rad(81.0))
    settings = vehicle_region_settings(VehicleParams())
    goal = (400.0, 750.0)  # the aim point one range beyond the target
    obstacles = ObstacleSet.from_polygons(scenario.world().obstacles)
    region = process(scan(pose, obstacles), settings, goal=goal, speed=20.0)
    assert all(region.sub_regions[q.opening].vertices[:, 1].max() < 330.0
               for q in region.sequences)  # fmt: skip
    offered = with_pocket(region, goal, settings.max_sequences)
    pocket = region.sub_regions[offered.sequences[0].opening]
    assert pocket.kind == "triangle"
    assert pocket.vertices[:, 1].max() > 360.0  # reaches the second wall (y = 370 - margin)
    assert len(offered.sequences) <= settings.max_sequences
