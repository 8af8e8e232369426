"""The closed loop round a tight corner at walking speed: with the paper's planning model alone
(``low_speed_model = "none"``) every plan keeps 1 m/s for the 9 s horizon floor, more than the
pocket the inner wall leaves in view, and the braking fallback stops the truck; the kinematic
blend plans the slow turn and drives round (docs/planner.md, "Walking speed")."""

import numpy as np
import pytest

from agv_core.planning import PlannerSettings
from agv_core.sim.closed_loop import STOPPED_SPEED, Simulation
from agv_core.sim.corridors import CorridorSpec, make_corridor
from agv_core.vehicle.params import VehicleParams
from agv_core.vehicle.planning_model import LowSpeedBlend

# An 8 m road with a 90 deg left turn on an 8 m centreline radius, 10 m after the start; the
# truck starts at 2 m/s, 2.5 m from the right-hand wall (the outside of the turn). (On a 9 m
# road with a 10 m radius the paper's model alone drives round too, once the goal's pocket is
# offered.)
CORNER = CorridorSpec(
    kind="corner", free_width=8.0, radius=8.0, lead=10.0, length=50.0, start_speed=2.0,
    start_gap=2.5,
)  # fmt: skip


@pytest.mark.parametrize(("model", "outcome"), [("none", "stuck"), ("kinematic", "reached")])
def test_a_tight_corner_from_walking_speed_is_driven_round_with_the_blend(model, outcome):
    settings = PlannerSettings(low_speed_model=model)
    s = Simulation(make_corridor(CORNER), "variable", planner_settings=settings).run()
    assert s["outcome"] == outcome
    assert s["min_clearance_m"] > 0.0
    if outcome == "reached":
        assert s["min_rear_fz_n"] > VehicleParams().F_z_threshold
        # It came round the corner slowly: below U_high, where the paper's model takes over.
        assert s["min_speed_mps"] < LowSpeedBlend().U_high


def test_a_truck_stopped_once_on_a_fallback_goes_on_when_a_plan_succeeds_again():
    """A 7 m corner of 10 m radius from 2 m/s, 1.75 m off the outer wall: a braking fallback
    stops the truck in the bend, and the next plans drive it round; the run is stuck only
    once the truck has stood, the planner falling back, for STUCK_TIME (docs/benchmark.md,
    "Corridors at walking speed")."""
    spec = CorridorSpec(kind="corner", free_width=7.0, radius=10.0, start_speed=2.0,
                        start_gap=1.75)  # fmt: skip
    sim = Simulation(make_corridor(spec), "variable")
    s = sim.run()
    assert s["outcome"] == "reached"
    assert s["min_clearance_m"] > 0.0
    t, U = sim.trace.column("t"), sim.trace.column("U")
    ends = [r.t + sim.planner.settings.t_exec for r in sim.trace.replans]
    stood = [
        r.is_fallback and float(np.interp(end, t, U)) < STOPPED_SPEED
        for r, end in zip(sim.trace.replans, ends, strict=True)
    ]
    assert any(stood)
