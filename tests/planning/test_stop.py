"""A sequence that ends in a closed sub-region: the plan ends where the truck can still brake to
rest before the sub-region's far line (docs/planner.md, "Which sequences the closed loop
offers")."""

import numpy as np

from agv_core.planning import ConvexRegion, Goal, Planner, PlanningState
from agv_core.planning.candidates import far_lines
from agv_core.planning.ocp import IU, IY, stop_distance
from agv_core.vehicle.envelope import a_x_min
from agv_core.vehicle.params import VehicleParams
from tests.planning.conftest import NORTH, TEST_SETTINGS

P = VehicleParams()


def wedge(half_angle_deg: float = 10.0, far: float = 60.0) -> ConvexRegion:
    """A sector with its apex at the sensor (origin) around north, closed at y = far."""
    a, b = np.deg2rad(90.0 + half_angle_deg), np.deg2rad(90.0 - half_angle_deg)
    left, right = (-np.sin(a), np.cos(a), 0.0), (np.sin(b), -np.cos(b), 0.0)
    return ConvexRegion.from_rows([left, right, (0.0, 1.0, far)], "triangle")


def test_only_the_far_line_of_a_sector_is_a_stop_line():
    rows = np.array([[*r] for r in zip(*(wedge().A, wedge().B, wedge().C), strict=True)])
    padded = np.vstack((rows, [0.0, 0.0, 1.0]))
    np.testing.assert_array_equal(far_lines(padded), [0.0, 0.0, 1.0, 0.0])


def test_a_closed_sequence_ends_where_the_truck_can_stop_before_its_far_line(cache):
    def end(closed: bool) -> tuple[float, float]:
        planner = Planner(TEST_SETTINGS, cache=cache)
        plan = planner.plan(
            PlanningState.first(0.0, 0.0, NORTH, 15.0),
            [[wedge()]],
            Goal(0.0, 400.0, approach_deg=90.0),
            closed=[closed],
        )
        c = plan.candidates[0]
        assert c.success, c.status
        X = c.solution.nodes.X
        return float(X[IY, -1]), float(X[IU, -1])

    smallest = np.min(-a_x_min(np.linspace(0.0, P.U_max, 100), P.envelope))  # 3.56 m/s^2
    b = TEST_SETTINGS.stop_decel_share * smallest
    y, U = end(True)
    assert y + stop_distance(U, b, P.J_max) <= 60.0 + 0.05
    y_open, U_open = end(False)  # unmarked, the plan ends as fast as Eq. (11) allows
    assert y_open + stop_distance(U_open, b, P.J_max) > 60.0 + 5.0
