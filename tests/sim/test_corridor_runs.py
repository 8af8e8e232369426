"""The real closed loop on corridor fields (``agv_core.sim.corridors``), the truck starting
1.75 m (the processor's erosion distance) from the right-hand wall: variable speed reaches the
far end without touching a wall, every tyre loaded. Short corridors and the default work budget
keep the runs brief and deterministic."""

import pytest

from agv_core.sim.closed_loop import Simulation
from agv_core.sim.corridors import CorridorSpec, make_corridor
from agv_core.sim.scenario import Goal, Obstacle, Scenario, Start, dumps, parse
from agv_core.vehicle.params import VehicleParams


def _run(kind: str, width: float, speed: float, gap: float = 1.75, footprint="point") -> dict:
    spec = CorridorSpec(
        kind=kind, free_width=width, start_speed=speed, start_gap=gap, footprint=footprint
    )
    return Simulation(make_corridor(spec), "variable").run()


@pytest.mark.parametrize(
    ("kind", "width", "speed", "gap"),
    [("straight", 4.5, 6.0, 1.75), ("straight", 5.5, 10.0, 1.75), ("straight", 7.0, 10.0, 1.75),
     ("straight", 9.0, 6.0, 1.75), ("s_bend", 7.0, 6.0, 1.75), ("s_bend", 9.0, 6.0, 1.75),
     ("corner", 9.0, 6.0, 2.5)],
)  # fmt: skip
def test_variable_speed_drives_the_corridor_to_its_end(kind, width, speed, gap):
    s = _run(kind, width, speed, gap)
    assert s["outcome"] == "reached"
    assert s["min_clearance_m"] > 0.0
    assert s["min_rear_fz_n"] > VehicleParams().F_z_threshold


def test_the_body_footprint_drives_a_narrow_straight_corridor_to_its_end():
    """With the body's circles kept in the sub-regions (docs/planner.md, "Footprint") the
    5.5 m corridor, a band of 2 m for the front axle, is still driven from its edge."""
    s = _run("straight", 5.5, 6.0, footprint="body")
    assert s["outcome"] == "reached"
    assert s["min_clearance_m"] > 0.0
    assert s["min_rear_fz_n"] > VehicleParams().F_z_threshold


def test_the_road_with_a_parked_car_is_driven_without_a_fallback():
    """roads-notes.md: a 10.5 m road (edges as thin strips at y = -1.75 and 8.75), the front
    axle 1.75 m above the lower edge at 22 m/s, a parked car at x 27.7-32.3, y 2.45-4.55 and
    the goal 83 m ahead. The band below the car is open all the way, so every replan has an
    OCP to solve and the truck drives past the car."""

    def strip(x0: float, x1: float, y0: float, y1: float) -> Obstacle:
        return Obstacle(vertices=((x0, y0), (x1, y0), (x1, y1), (x0, y1)))

    edges = [strip(x, x + 40.0, y, y + 0.3) for x in range(0, 160, 40) for y in (-2.05, 8.75)]
    road = Scenario(
        "roads_notes",
        Start(16.7, 0.0, 0.0, 22.0),
        Goal(99.7, 0.0, approach_deg=0.0, tolerance=5.0),
        (*edges, strip(27.7, 32.3, 2.45, 4.55)),
        max_time=30.0,
    )
    s = Simulation(parse(dumps(road)), "variable").run()
    assert s["outcome"] == "reached"
    assert s["fallbacks"] == 0
    assert s["min_clearance_m"] > 0.0
