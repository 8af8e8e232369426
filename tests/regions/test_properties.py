"""Properties of the safe region over random obstacle fields and poses (paper section 2).

Obstacles are boxes, circles, regular polygons, L and U shapes (concave), placed anywhere within
110 m (so some cross the range) and allowed to overlap, with every convex corner 90 deg or
blunter and none within 3 m of the sensor. Expectations are
computed here with shapely, from the obstacles themselves, independently of the processor.

"Seen by the LIDAR" means that the segment from the sensor crosses no obstacle the scan saw: an
obstacle narrower than the ray spacing (1.75 m at 100 m for 1 deg) can hide between two rays.

Stated tolerances:
- margin: every sub-region keeps at least ``margin - MARGIN_TOL`` from the part of every seen
  obstacle that lies in the field of view and within the range less half a ray spacing. The
  LIDAR sees nothing behind its field of view (where an obstacle that straddles a side may
  bulge towards the truck) nor beyond its range (openings reach the range, as in the paper),
  and a corner between two rays that saw nothing may reach half a ray spacing into the range;
  the processor's allowances for what hides between two rays hold for corners of 90 deg or
  blunter;
- coverage: tests/regions/test_coverage.py.
"""

from dataclasses import replace

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, Polygon, box

from agv_core.regions import SafeRegion, process
from agv_core.regions.margin import fov_wedge
from agv_core.sensing import LidarParams, Scan, scan
from agv_core.sim.clutter import random_field
from tests.regions.truck import SETTINGS

MARGIN_TOL = 0.05
GEOMETRY_TOL = 1e-6


@st.composite
def scenes(
    draw: st.DrawFn, clearance: float = 3.0, resolutions: tuple[float, ...] = (0.5, 1.0)
) -> tuple:
    pose = (
        draw(st.floats(-1e4, 1e4)),
        draw(st.floats(-1e4, 1e4)),
        draw(st.floats(-np.pi, np.pi)),
    )
    field_seed = draw(st.integers(0, 2**31))
    n = int(np.random.default_rng(field_seed).integers(0, 21))  # uniform: draw() favours 0
    obstacles = random_field(field_seed, n, pose, clearance=clearance)
    event(f"{n // 5 * 5}-{n // 5 * 5 + 4} obstacles")
    params = LidarParams(
        resolution_deg=draw(st.sampled_from(resolutions)),
        fov_deg=draw(st.sampled_from([180.0, 180.0, 120.0, 270.0, 360.0])),
    )
    speed = draw(st.floats(0.0, 30.0))
    goal = draw(st.none() | st.tuples(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4)))
    s = scan(pose, obstacles, params)
    return pose, obstacles, s, process(s, SETTINGS, goal=goal, speed=speed)


def _in_view(s: Scan) -> Polygon:
    """Field of view to the range less half a ray spacing, as a world polygon."""
    c, si = np.cos(s.heading), np.sin(s.heading)
    wedge = fov_wedge(np.deg2rad(s.params.fov_deg), s.params.range)
    moved = shapely.affinity.affine_transform(wedge, [c, -si, si, c, s.x, s.y])
    reach = s.params.range * (1 - 0.5 * np.sin(np.deg2rad(s.params.resolution_deg)))
    return moved.intersection(Point(s.x, s.y).buffer(reach, quad_segs=256))


def _half_plane_polygon(a: float, b: float, c: float, far: float, centre: np.ndarray) -> Polygon:
    """The half-plane a x + b y <= c clipped to a big square around ``centre``."""
    n = np.array([a, b])
    t = np.array([-b, a])
    foot = centre + (c - n @ centre) * n
    return Polygon(
        [foot + far * t, foot + far * t - 2 * far * n, foot - far * t - 2 * far * n, foot - far * t]
    )


def check_convex_and_exact(region: SafeRegion) -> None:
    for sub in region.sub_regions:
        poly = Polygon(sub.vertices)
        assert poly.is_valid and poly.area > 0
        assert poly.convex_hull.area <= poly.area * (1 + 1e-9) + 1e-9
        assert sub.n_lines <= 4
        assert np.allclose(sub.A**2 + sub.B**2, 1.0)
        residual = np.outer(sub.vertices[:, 0], sub.A) + np.outer(sub.vertices[:, 1], sub.B) - sub.C
        assert residual.max() < GEOMETRY_TOL
        assert np.all((np.abs(residual) < GEOMETRY_TOL).sum(axis=1) >= 2)
        assert sub.contains(sub.vertices, tol=GEOMETRY_TOL).all()
        assert not sub.contains(sub.vertices.mean(axis=0) + np.full(2, 1e4)).any()
        centre = sub.vertices.mean(axis=0)
        clipped = box(*Point(*centre).buffer(500.0).bounds)
        for a, b, c in zip(sub.A, sub.B, sub.C, strict=True):
            clipped = clipped.intersection(_half_plane_polygon(a, b, c, 1000.0, centre))
        assert clipped.symmetric_difference(poly).area < GEOMETRY_TOL * max(1.0, poly.area)


def check_disjoint_and_neighbours(region: SafeRegion) -> None:
    polys = [Polygon(s.vertices) for s in region.sub_regions]
    tree = shapely.STRtree(polys)
    for i, j in zip(*tree.query(polys, predicate="intersects"), strict=True):
        if i < j:  # snap-rounded overlay: plain GEOS overlay can fail on shared edges
            assert shapely.intersection(polys[i], polys[j], grid_size=1e-9).area < GEOMETRY_TOL
    for sub in region.sub_regions:
        for j in sub.neighbours:
            assert sub.index in region.sub_regions[j].neighbours
            shared = polys[j].boundary.intersection(polys[sub.index].buffer(GEOMETRY_TOL))
            assert shared.length > 1e-3


def check_in_range_seen_and_clear(region: SafeRegion, s: Scan, obstacles: list) -> None:
    sensor = np.array([s.x, s.y])
    view = _in_view(s)
    hits = shapely.points(s.points[s.hit])
    seen = [o for o in obstacles if len(hits) and shapely.distance(o.boundary, hits).min() < 1e-6]
    seen_parts = [o.intersection(view) for o in seen]
    rng = np.random.default_rng(0)
    for sub in region.sub_regions:
        poly = Polygon(sub.vertices)
        assert np.hypot(*(sub.vertices - sensor).T).max() <= s.params.range + GEOMETRY_TOL
        centre = sub.vertices.mean(axis=0)
        w = rng.dirichlet(np.ones(len(sub.vertices)), size=6)
        samples = np.vstack([centre + 0.999 * (sub.vertices - centre), w @ sub.vertices])
        for p in samples:
            ray = LineString([sensor, p])
            assert not any(ray.intersects(o) for o in seen), "a point the LIDAR cannot see"
        for part in seen_parts:
            if not part.is_empty:
                assert poly.distance(part) >= region.margin - MARGIN_TOL


def check_sequences(region: SafeRegion) -> None:
    assert len(region.sequences) <= SETTINGS.max_sequences
    scores = [q.score for q in region.sequences]
    assert scores == sorted(scores, reverse=True)
    for seq in region.sequences:
        assert seq.indices[0] == region.first
        assert len(set(seq.indices)) == len(seq.indices)
        for i, j in zip(seq.indices, seq.indices[1:], strict=False):
            assert j in region.sub_regions[i].neighbours
        end = region.sub_regions[seq.opening]
        assert end.kind == "opening" and end.feasible
    if region.first is None:
        assert region.sub_regions == () and region.sequences == ()


@settings(max_examples=75, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scene=scenes())
def test_sub_regions_are_exact_convex_and_disjoint(scene: tuple) -> None:
    _, _, _, region = scene
    check_convex_and_exact(region)
    check_disjoint_and_neighbours(region)
    check_sequences(region)


@settings(max_examples=75, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scene=scenes())
def test_sub_regions_are_in_range_seen_and_clear_of_obstacles(scene: tuple) -> None:
    _, obstacles, s, region = scene
    check_in_range_seen_and_clear(region, s, obstacles)


def _turning_disks(pose: tuple, radius: float, scale: float) -> Polygon:
    x, y, h = pose
    left = Point(x - radius * np.sin(h), y + radius * np.cos(h)).buffer(
        radius * scale, quad_segs=256
    )
    right = Point(x + radius * np.sin(h), y - radius * np.cos(h)).buffer(
        radius * scale, quad_segs=256
    )
    return left.union(right)


@settings(max_examples=75, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scene=scenes())
def test_an_opening_is_feasible_exactly_when_it_leaves_the_turning_circles(scene: tuple) -> None:
    """The turning-circle test alone decides exactly; the reach test only removes openings."""
    pose, _, s, region = scene
    radius = region.turning_radius
    speed = float(np.sqrt(radius * SETTINGS.a_y_max))  # same circles
    circles_only = process(s, replace(SETTINGS, reach_test=False), speed=speed)
    assert circles_only.turning_radius == pytest.approx(radius)
    inner, outer = _turning_disks(pose, radius, 1 - 1e-4), _turning_disks(pose, radius, 1 + 1e-4)
    for i in circles_only.openings:
        poly = Polygon(circles_only.sub_regions[i].vertices)
        if poly.difference(outer).area > 1e-3:
            assert circles_only.sub_regions[i].feasible
        elif poly.within(inner):
            assert not circles_only.sub_regions[i].feasible
        if region.sub_regions[i].feasible:
            assert circles_only.sub_regions[i].feasible
