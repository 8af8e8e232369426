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
    [("straight", 7.0, 10.0), ("straight", 9.0, 6.0), ("s_bend", 7.0, 6.0), ("s_bend", 9.0, 6.0),
     ("corner", 9.0, 10.0)],
)  # fmt: skip
def test_variable_speed_drives_the_corridor_to_its_end(kind, width, speed):
    s = _run(kind, width, speed)
    assert s["outcome"] == "reached"
    assert s["min_clearance_m"] > 0.0
    assert s["min_rear_fz_n"] > VehicleParams().F_z_threshold
