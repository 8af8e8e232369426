"""The closed loop round a tight corner at walking speed: with the paper's planning model alone
(``low_speed_model = "none"``) every plan keeps 1 m/s for the 9 s horizon floor, more than the
pocket the inner wall leaves in view, and the braking fallback stops the truck; the kinematic
blend plans the slow turn and drives round (docs/planner.md, "Walking speed")."""

import pytest

from agv_core.planning import PlannerSettings
from agv_core.sim.closed_loop import Simulation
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
