"""The braking fallback in a real corridor: it follows the bend and ends at rest in it.

The truck is 5 m into the 90 deg corner of ``agv_core.sim.corridors`` (7 m free width,
centreline radius 30 m) on the centreline, heading along its tangent at 10 m/s, with no
candidate to execute. Braking straight takes about 11 m (U^2 / 2|a_x,min| plus the jerk ramp),
and straight on the tangent the outer wall lies 15 m ahead (sqrt(33.5^2 - 30^2)): the truck
would leave the band the processor keeps 1.6 m from it. The region is the processor's, from a
LIDAR scan of the walls; the plans are checked against the sub-regions' polygons with shapely
(their vertices, not the half-plane rows the fallback reads) and against the walls.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from agv_core.planning import PlannerSettings, PlanningState
from agv_core.planning.fallback import fallback_plan, straight_braking
from agv_core.planning.footprint import body_circles
from agv_core.planning.room import checked_points
from agv_core.plant.driver import Driver, Reference
from agv_core.plant.plant import Plant
from agv_core.regions.processor import process
from agv_core.sensing.lidar import ObstacleSet, scan
from agv_core.sim.closed_loop import braking_room
from agv_core.sim.corridors import CorridorSpec, make_corridor, walls
from agv_core.sim.truck import vehicle_region_settings
from agv_core.sim.world import footprint
from agv_core.vehicle.params import VehicleParams

P = VehicleParams()
SPEC = CorridorSpec(kind="corner", free_width=7.0)
SCENARIO = make_corridor(SPEC)
GOAL = (SCENARIO.goal.x, SCENARIO.goal.y)
WALLS = shapely.union_all(walls(SPEC))
REGION_SETTINGS = SCENARIO.region_settings(vehicle_region_settings(P))
OBSTACLES = ObstacleSet.from_polygons(SCENARIO.world().obstacles)


def _nowhere(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """No rest of a previous plan is reusable."""
    return np.zeros(np.shape(np.atleast_1d(x)), dtype=bool)


def _in_the_bend(s: float) -> tuple[float, float, float]:
    """The centreline pose s metres into the corner (front axle point, heading)."""
    a = s / SPEC.radius
    return SPEC.lead + SPEC.radius * math.sin(a), SPEC.radius * (1.0 - math.cos(a)), a


def _region(pose: tuple[float, float, float], speed: float):
    return process(scan(pose, OBSTACLES, SCENARIO.lidar), REGION_SETTINGS, goal=GOAL, speed=speed)


def _covered(region, points: np.ndarray) -> np.ndarray:
    """Which (n, 2) points lie in the union of the sub-regions' polygons (1 um tolerance)."""
    union = shapely.union_all([Polygon(sub.vertices) for sub in region.sub_regions])
    return shapely.covers(union.buffer(1e-6), shapely.points(points))


@pytest.mark.parametrize("footprint_kind", ["point", "body"])
def test_in_a_bend_the_fallback_brakes_along_the_corridor_where_straight_braking_leaves_it(
    footprint_kind,
):
    settings = replace(PlannerSettings(), footprint=footprint_kind)
    x, y, psi = _in_the_bend(5.0)
    region = _region((x, y, psi), 10.0)
    state = PlanningState.first(x, y, psi, 10.0)
    straight = straight_braking(state, P, settings)
    assert not np.all(_covered(region, np.column_stack((straight.x, straight.y))))

    plan = fallback_plan((), None, state, 0.5, _nowhere, P, settings, braking_room(region), GOAL)
    path = plan.trajectory
    assert plan.is_fallback and "chain" in plan.reason and "out of" not in plan.reason
    assert path.U[-1] < 0.5  # it comes to rest (U_STOPPED)
    assert np.all(_covered(region, np.column_stack((path.x, path.y))))
    if footprint_kind == "body":
        centres = checked_points(path, body_circles(P, settings.body_circles).offsets)
        ahead = ~np.isnan(centres[..., 0])  # the centres ahead of the start line
        assert np.all(_covered(region, centres[ahead]))
    # the planning point keeps more than half the truck's width from the walls all along
    gaps = shapely.distance(WALLS, shapely.points(np.column_stack((path.x, path.y))))
    assert gaps.min() > P.width / 2.0


def test_after_a_braking_fallback_in_the_bend_the_truck_is_at_rest_and_stays_there():
    """The 14-DoF plant, 10 m/s, 5 m into the corner; every 0.5 s a new scan and a braking
    fallback (no candidate) from the measured state, executed by the driver: the truck stops
    in the corridor, off the walls, and does not creep on (the powertrain drives the wheels at
    idle unless the brake holds)."""
    plant, driver, settings = Plant(), Driver(P), PlannerSettings()
    x, y, psi = _in_the_bend(5.0)
    plant.reset(x, y, psi, 10.0)
    previous, speeds, clearance = None, [], []
    for _ in range(30):  # 15 s
        s = plant.state
        pose = (s.front_x, s.front_y, s.psi)
        if previous is None:
            state = PlanningState.first(*pose, s.u, s.v, s.r, s.delta)
        else:
            state = PlanningState.measured(*pose, s.u, s.v, s.r, previous)
        room = braking_room(_region(pose, max(s.u, 0.0)))
        previous = fallback_plan((), previous, state, 0.5, _nowhere, P, settings, room, GOAL)
        c = previous.commands
        reference = Reference(c.t + s.t, c.delta_f, c.U, c.a_x)
        for _ in range(25):
            new = plant.step(driver.follow(reference, plant.state.t, plant.state, 0.02))
            speeds.append(new.u)
            body = footprint(new.front_x, new.front_y, new.psi, P)
            clearance.append(float(shapely.distance(WALLS, body)))
    speeds = np.array(speeds)
    t = 0.02 * np.arange(1, len(speeds) + 1)
    assert speeds.max() <= 10.0 + 1e-6
    # braking from 10 m/s at about 4 m/s^2 takes 2.5-3.5 s; at rest within 6 s, and it stays
    assert np.all(np.abs(speeds[t >= 6.0]) < 0.05)
    assert min(clearance) > 0.0
