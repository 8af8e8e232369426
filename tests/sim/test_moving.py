"""Moving obstacles: the world moves them, the loop collides with them, files carry them."""

import math
from pathlib import Path

import pytest

from agv_core.sensing import box
from agv_core.sim import scenario as sc
from agv_core.sim.closed_loop import Simulation
from agv_core.sim.fields import FieldSpec, make_field
from agv_core.sim.world import World, footprint
from agv_core.vehicle.params import VehicleParams

FIELDS = Path(__file__).resolve().parents[2] / "assets" / "scenarios"

MOVING = """
name = "moving"
[start]
x = 0.0
y = 0.0
heading_deg = 90.0
speed = 0.0
[goal]
x = 0.0
y = 100.0
[[obstacles]]
polygon = [[-4.1, -2.0], [-2.1, -2.0], [-2.1, 0.0], [-4.1, 0.0]]
velocity = [5.0, 0.0]
[[obstacles]]
circle = { center = [30.0, 50.0], radius = 2.0 }
[planner]
mode = "constant"
"""


def test_an_obstacle_moves_by_its_velocity_times_the_time():
    world = World((box((1.0, 0.5), 2.0, 1.0), box((10.0, 10.0), 1.0, 1.0)), ((3.0, -4.0), (0, 0)))
    later = world.at(2.5)
    # (0, 0)-(2, 1) moved by 2.5 s x (3, -4) m/s = (7.5, -10) m; the other stands
    assert later.obstacles[0].bounds == pytest.approx((7.5, -10.0, 9.5, -9.0))
    assert later.obstacles[1].bounds == world.obstacles[1].bounds
    assert later.at(1.5).obstacles[0].bounds == world.at(4.0).obstacles[0].bounds
    assert World((box((0.0, 0.0), 1.0, 1.0),)).at(7.0).obstacles[0].bounds == (
        -0.5, -0.5, 0.5, 0.5,
    )  # fmt: skip


def test_a_world_refuses_velocities_that_do_not_match_its_obstacles():
    with pytest.raises(ValueError, match="velocities"):
        World((box((0.0, 0.0), 1.0, 1.0),), ((1.0, 0.0), (2.0, 0.0)))


def test_a_moving_box_runs_into_the_standing_truck_when_it_has_covered_the_gap():
    """The truck stands (constant mode at 0 m/s) with its front axle at the origin heading +y:
    its body spans x in [-1.1, 1.1]. The box's right side starts at x = -2.1 and closes the
    1.0 m gap at 5 m/s: contact at t = 0.2 s, so the run ends as a collision at the first
    20 ms plant step at or after 0.2 s."""
    scenario = sc.parse(MOVING)
    sim = Simulation(scenario, "constant")
    summary = sim.run()
    assert summary["outcome"] == "collision"
    t_end = sim.trace.rows[-1][0]
    dt = sim.plant.params.control_period
    assert 0.2 - 1e-9 <= t_end < 0.2 + dt + 1e-9
    s = sim.plant.state
    assert math.hypot(s.front_x, s.front_y) < 0.05  # it stood
    body = footprint(s.front_x, s.front_y, s.psi, VehicleParams())
    assert sim.world.at(t_end).colliding(body) == (0,)
    assert not sim.world.at(t_end - dt).colliding(body)


def test_velocity_round_trips_and_is_dropped_when_at_rest():
    scenario = sc.parse(MOVING)
    assert scenario.obstacles[0].velocity == (5.0, 0.0)
    assert scenario.obstacles[1].velocity == (0.0, 0.0)
    text = sc.dumps(scenario)
    assert text.count("velocity") == 1
    assert sc.parse(text, default_name="moving") == scenario
    assert scenario.world().velocities == ((5.0, 0.0), (0.0, 0.0))
    assert sc.parse(MOVING.replace("velocity = [5.0, 0.0]", "")).world().velocities == ()


@pytest.mark.parametrize(
    ("value", "problem"),
    [
        ("[nan, 0.0]", "finite"),
        ("[0.0, inf]", "finite"),
        ("[5.0]", "pair"),
        ("[5.0, 0.0, 1.0]", "pair"),
        ("5.0", "pair"),
        ('"fast"', "pair"),
        ('["5", 0.0]', "number"),
        ("[true, 0.0]", "number"),
        ("[1e9, 0.0]", "50"),
        ("[40.0, 40.0]", "50"),
        ("{ x = 1.0, y = 0.0 }", "pair"),
    ],
)
def test_bad_velocities_are_refused_naming_the_file_and_the_field(value, problem):
    text = MOVING.replace("velocity = [5.0, 0.0]", f"velocity = {value}")
    with pytest.raises(sc.ScenarioError) as info:
        sc.parse(text, "field.toml")
    error = info.value
    assert error.source == "field.toml" and error.where == "obstacles[0].velocity"
    assert problem in error.problem
    assert str(error).startswith("field.toml: obstacles[0].velocity: ")


def test_the_speed_limit_is_inclusive():
    text = MOVING.replace("velocity = [5.0, 0.0]", "velocity = [30.0, 40.0]")
    assert sc.parse(text).obstacles[0].velocity == (30.0, 40.0)


@pytest.mark.parametrize("name", ["crossing", "oncoming", "overtake", "gap_crossing"])
def test_the_shipped_moving_scenarios_load_with_a_moving_obstacle(name):
    scenario = sc.load(FIELDS / f"{name}.toml")
    assert any(o.moving for o in scenario.obstacles)
    assert scenario.world().moving


@pytest.fixture(scope="module")
def crossing_runs():
    scenario = sc.load(FIELDS / "crossing.toml")
    runs = {}
    for mode, track in (("variable", True), ("constant", True), ("constant", False)):
        sim = Simulation(scenario, mode, track_motion=track)
        estimates = []

        def moving(frame, sim=sim, estimates=estimates):
            settings = sim.tracker.settings
            estimates.extend(t.velocity for t in frame.tracks if t.moving(settings))

        runs[mode, track] = (sim.run(moving), sim, estimates)
    return runs


@pytest.mark.parametrize("mode", ["variable", "constant"])
def test_with_tracking_the_truck_lets_the_crossing_box_pass_and_reaches_the_goal(
    crossing_runs, mode
):
    """The box is tracked as moving over several cycles, each estimate within the ray-spacing
    bound of its true (5, 0) m/s (2 s / dt with s the spacing at the LIDAR's 100 m range;
    tests/sensing/test_tracking.py)."""
    summary, _, estimates = crossing_runs[mode, True]
    assert summary["outcome"] == "reached"
    assert summary["min_clearance_m"] > 0.0
    assert len(estimates) >= 3
    bound = 2.0 * 100.0 * math.radians(0.5) / 0.5
    assert all(math.hypot(vx - 5.0, vy) <= bound for vx, vy in estimates)


def test_at_constant_speed_without_tracking_the_truck_runs_into_the_crossing_box(crossing_runs):
    """The planner that reads each scan as standing still keeps to the straight line, which the
    box crosses just as the truck (held at 10 m/s) gets there: 80 m in 8 s."""
    summary, sim, _ = crossing_runs["constant", False]
    assert summary["outcome"] == "collision"
    assert 7.0 < sim.t < 9.0


def test_a_plan_that_keeps_out_of_an_oncoming_obstacle_at_its_own_times_is_driven():
    """Field 6 of the moving preset at 20 m/s: from 0.5 s on the sweep of an oncoming circle
    (5.6 m/s) leaves every plan outside its sub-regions, and braking straight met it at 2.5 s.
    A converged plan that keeps out of where it is at each of the plan's times
    (planning/keep_out.py) is driven instead, and the truck reaches the goal."""
    spec = FieldSpec(
        density=4.0, moving_share=0.5, moving_speed_min=2.0, moving_speed_max=8.0, index=6,
        start_speed=20.0,
    )  # fmt: skip
    sim = Simulation(make_field(spec), "variable")
    reasons = []
    summary = sim.run(lambda frame: reasons.append(frame.plan.reason))
    assert summary["outcome"] == "reached"
    assert summary["min_clearance_m"] > 0.0
    assert any("clear of the moving obstacles" in r for r in reasons)
