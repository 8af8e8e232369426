"""Corridors barely wider than the truck: the safe band between two walls seen at grazing
incidence stays one connected band, and a truck standing on its margin is in its first
sub-region. The expected numbers come from the geometry of the walls, the margin and the ray
spacing, not from the processor."""

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from agv_core.planning.settings import PlannerSettings
from agv_core.regions import process
from agv_core.regions.sequences import shortest_paths
from agv_core.sensing import ObstacleSet, box, scan
from agv_core.sim.corridors import CorridorSpec, walls
from tests.regions.truck import SETTINGS

EROSION = SETTINGS.margin + SETTINGS.simplify_tol  # 1.75 m
EPS = math.radians(0.5)  # the default LIDAR's ray spacing


def _band_points(half_width: float, sensor_y: float, reach: float) -> list[tuple[float, float]]:
    """Points of the band on the corridor's axis, 3 m to ``reach`` ahead, that lie inside what
    the processor may keep at their range r: the wall less the erosion (the margin plus the
    simplification tolerance), the tolerance once more (Douglas-Peucker keeps the lines within
    it of the returns), and 2.5 ray spacings r sin(eps) (the return pulled in by 1.5 of them
    along its ray, the grazing surface moved in by one, square to it), plus 2 cm."""
    out = []
    for x in np.arange(3.0, reach, 1.0):
        r = math.hypot(x, sensor_y)
        room = half_width - EROSION - SETTINGS.simplify_tol - 2.5 * r * math.sin(EPS) - 0.02
        if room > 0.0:
            out.append((float(x), 0.0))
    return out


def _straight(width: float, gap: float) -> tuple[list[Polygon], tuple[float, float, float]]:
    spec = CorridorSpec(free_width=width, length=120.0, start_gap=gap)
    return walls(spec), (0.0, min(gap - width / 2.0, 0.0), 0.0)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    width=st.floats(4.6, 9.0),
    side=st.floats(0.0, 1.0),
    heading_deg=st.floats(-1.5, 1.5),
)
def test_the_band_between_grazing_walls_stays_one_connected_band(width, side, heading_deg):
    """Anywhere across the band (from on the margin's edge to its middle) and heading almost
    along the walls, every point of the band's axis that the LIDAR's resolution leaves inside
    the margin lies in a sub-region reached from the first one."""
    half = width / 2.0
    y = -(half - EROSION) * (1.0 - side)  # from the right-hand edge of the band to the axis
    pose = (0.0, y, math.radians(heading_deg))
    obstacles = walls(CorridorSpec(free_width=width, length=120.0))
    region = process(scan(pose, ObstacleSet.from_polygons(obstacles)), SETTINGS, goal=(200.0, 0.0))
    points = _band_points(half, y, 95.0)
    assert points, "the geometry leaves no band to check"
    paths = shortest_paths([s.neighbours for s in region.sub_regions], region.first)
    for p in points:
        holding = [s.index for s in region.sub_regions if s.contains(np.array(p), tol=1e-6)[0]]
        assert holding, f"{p} lies in no sub-region"
        assert any(i in paths for i in holding), f"{p} is cut off from the first sub-region"


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(width=st.floats(4.4, 8.0), offset=st.floats(-0.03, 0.03))
def test_a_truck_on_the_margin_is_in_its_first_sub_region(width, offset):
    """The truck 1.75 m (the erosion distance) from the right wall, give or take 3 cm: its path
    straight ahead, 1-5 m on, lies within the planner's tolerated slack (0.25 m,
    ``max_region_violation``) of the first sub-region, which leads on along the band."""
    obstacles, pose = _straight(width, EROSION + offset)
    region = process(scan(pose, ObstacleSet.from_polygons(obstacles)), SETTINGS, goal=(200.0, 0.0))
    first = Polygon(region.sub_regions[region.first].vertices)
    for x in (1.0, 2.0, 3.0, 4.0, 5.0):
        assert first.distance(Point(x, pose[1])) <= PlannerSettings().max_region_violation
    paths = shortest_paths([s.neighbours for s in region.sub_regions], region.first)
    far = _band_points(width / 2.0, pose[1], 95.0)[-1]
    assert any(
        s.contains(np.array(far), tol=1e-6)[0] and s.index in paths for s in region.sub_regions
    )


def test_the_road_with_a_parked_car_leads_past_it_to_an_opening():
    """docs: the straight road of roads-notes.md. A 10.5 m road, its edges thin strips at
    y = -1.75 and 8.75, the truck's front axle 1.75 m above the lower one at 22 m/s, a parked
    car at x 27.7-32.3, y 2.45-4.55: below the car the band y in [-0.15, 0.85] (margin 1.6 m)
    is open all the way, so a sequence must lead past the car to an opening."""
    strips = [box((x + 20.0, y), 40.0, 0.3) for x in range(0, 160, 40) for y in (-1.9, 8.9)]
    car = box((30.0, 3.5), 4.6, 2.1)
    pose = (16.7, 0.0, 0.0)
    region = process(
        scan(pose, ObstacleSet.from_polygons([*strips, car])),
        SETTINGS,
        goal=(200.0, 0.0),
        speed=22.0,
    )
    assert region.sequences
    ends = [region.sub_regions[q.opening] for q in region.sequences]
    assert all(s.kind == "opening" and s.feasible for s in ends)
    assert max(float(s.vertices[:, 0].max()) for s in ends) > 16.7 + 90.0
