"""The real closed loop on corridor fields (``agv_core.sim.corridors``), the truck starting
1.75 m (the processor's erosion distance) from the right-hand wall: variable speed reaches the
far end without touching a wall, every tyre loaded. Short corridors and the default work budget
keep the runs brief and deterministic."""

import pytest

from agv_core.sim.closed_loop import Simulation
from agv_core.sim.corridors import CorridorSpec, make_corridor
from agv_core.vehicle.params import VehicleParams


def _run(kind: str, width: float, speed: float) -> dict:
    spec = CorridorSpec(kind=kind, free_width=width, start_speed=speed, start_gap=1.75)
    return Simulation(make_corridor(spec), "variable").run()


@pytest.mark.parametrize(
    ("kind", "width", "speed"),
    [("straight", 7.0, 10.0), ("straight", 9.0, 6.0), ("s_bend", 7.0, 6.0), ("s_bend", 9.0, 6.0)],
)
def test_variable_speed_drives_the_corridor_to_its_end(kind, width, speed):
    s = _run(kind, width, speed)
    assert s["outcome"] == "reached"
    assert s["min_clearance_m"] > 0.0
    assert s["min_rear_fz_n"] > VehicleParams().F_z_threshold
    # the start speed is held where the band is wide enough to see far (straight) or slowed
    # for the bend, never to a crawl
    assert s["min_speed_mps"] > 0.5 * speed


@pytest.mark.xfail(strict=True, reason="docs/benchmark.md, Corridors: stuck in the bend")
def test_variable_speed_drives_a_90_deg_corner_to_its_end():
    assert _run("corner", 9.0, 6.0)["outcome"] == "reached"
