"""Shared planner fixtures: one solver cache for the whole session (a build takes 0.1-0.5 s)."""

import numpy as np
import pytest

from agv_core.planning import ConvexRegion, PlannerSettings, SolverCache
from agv_core.vehicle.params import VehicleParams

# Generous caps: the tests check what the OCP computes, never how fast (bench/solve_time.py).
TEST_SETTINGS = PlannerSettings(solve_time_cap=3.0, warm_solve_time_cap=3.0, step_time_cap=20.0)
NORTH = np.pi / 2


def corridor_north(half_width: float = 5.0) -> ConvexRegion:
    """|x| <= half_width, y >= -5: a straight corridor heading north from the origin."""
    return ConvexRegion.from_rows(
        [(1, 0, half_width), (-1, 0, half_width), (0, -1, 5.0)], "opening"
    )


def l_shape(y_top: float = 40.0) -> tuple[ConvexRegion, ConvexRegion]:
    """Phase 1 goes north in |x| <= 6 up to y_top; phase 2 goes east in 20 <= y <= y_top."""
    north = ConvexRegion.from_rows([(1, 0, 6), (-1, 0, 6), (0, -1, 5), (0, 1, y_top)])
    east = ConvexRegion.from_rows([(0, -1, -20), (0, 1, y_top), (-1, 0, 6), (1, 0, 150)])
    return north, east


@pytest.fixture(scope="session")
def cache() -> SolverCache:
    return SolverCache(VehicleParams())
