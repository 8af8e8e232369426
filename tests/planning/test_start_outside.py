"""A start outside its first sub-region: the slack a plan is accepted with grows by as much.

The truck can drift past the eroded boundary (an executed plan uses up to
``max_region_violation`` of slack, the plant tracks it with an error); the nodes just after
the start then cannot be inside, so with the fixed tolerance every plan failed and the
braking fallback stopped the truck out there.
"""

import numpy as np
import pytest

from agv_core.planning import ConvexRegion, Goal, Planner, PlanningState
from agv_core.planning.candidates import slack_allowed
from agv_core.vehicle.params import VehicleParams
from tests.planning.conftest import NORTH, TEST_SETTINGS


def lane(half_width: float) -> ConvexRegion:
    """|x| <= half_width, y from -5 to 60: a lane north, closed ahead (a pocket)."""
    return ConvexRegion.from_rows(
        [(1, 0, half_width), (-1, 0, half_width), (0, -1, 5.0), (0, 1, 60.0)]
    )


def plan_from(x0: float, settings=TEST_SETTINGS):
    """A plan at walking speed (0.5 m/s), where the truck moves sideways slowly."""
    planner = Planner(settings, VehicleParams())
    return planner.plan(
        PlanningState.first(x0, 0.0, NORTH, 0.5),
        [[lane(1.0)]],
        Goal(0.0, 200.0, approach_deg=90.0),
        closed=[True],
    ).candidates[0]


def test_the_allowance_adds_the_start_outside_up_to_the_tolerance_again():
    tol = TEST_SETTINGS.max_region_violation
    assert slack_allowed(TEST_SETTINGS, 0.0) == tol
    assert slack_allowed(TEST_SETTINGS, 0.1) == pytest.approx(tol + 0.1)
    assert slack_allowed(TEST_SETTINGS, 5.0) == pytest.approx(2 * tol)


@pytest.mark.parametrize("outside", [0.35, 0.45])
def test_a_start_outside_the_lane_is_planned_back_into_it(outside):
    c = plan_from(1.0 + outside)
    assert c.success, (c.status, c.max_violation)
    # Only the first node after the start is still outside (by less than the start), every
    # later one is in the lane; with the fixed tolerance this plan was not usable.
    slack = c.solution.nodes.slack
    assert TEST_SETTINGS.max_region_violation < c.max_violation <= outside
    assert slack[0] == pytest.approx(c.max_violation) and np.all(slack[1:] < 1e-3)


def test_a_start_farther_out_than_twice_the_tolerance_is_not_accepted():
    c = plan_from(1.0 + 0.6)
    assert not c.success and c.max_violation > 2 * TEST_SETTINGS.max_region_violation
