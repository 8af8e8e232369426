"""The planar LIDAR: ranges from geometry, checked against shapely ray casting."""

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, Polygon

from agv_core.sensing import Lidar, LidarParams, ObstacleSet, Scan, box, scan
from agv_core.sim.clutter import random_field


def test_default_scan_has_361_rays_over_180_degrees() -> None:
    s = scan((0.0, 0.0, 0.3), [])
    assert len(s.angles) == 361
    assert s.angles[0] == pytest.approx(0.3 - np.pi / 2)
    assert s.angles[-1] == pytest.approx(0.3 + np.pi / 2)
    assert np.allclose(np.diff(s.angles), np.deg2rad(0.5))
    assert not s.hit.any()
    assert np.all(s.ranges == 100.0)


def test_full_circle_has_no_duplicate_ray() -> None:
    s = scan((0.0, 0.0, 0.0), [], LidarParams(fov_deg=360.0, resolution_deg=1.0))
    assert len(s.angles) == 360
    assert np.allclose(np.diff(s.angles), np.deg2rad(1.0))


def test_wall_ranges_follow_the_cosine_law() -> None:
    # a wall along x = 10 seen from the origin facing +x: range 10/cos(theta)
    wall = box((11.0, 0.0), 2.0, 400.0)
    s = scan((0.0, 0.0, 0.0), [wall], LidarParams(range=100.0, resolution_deg=1.0))
    theta = s.angles
    expected = np.where(np.abs(10.0 / np.cos(theta)) <= 100.0, 10.0 / np.cos(theta), 100.0)
    seen = np.cos(theta) > 0.1
    assert np.allclose(s.ranges[seen], expected[seen], atol=1e-9)
    assert np.array_equal(s.hit[seen], expected[seen] < 100.0)


def test_ranges_stop_at_the_range() -> None:
    far = box((0.0, 150.0), 10.0, 10.0)
    s = scan((0.0, 0.0, np.pi / 2), [far])
    assert not s.hit.any()


def test_sensor_inside_an_obstacle_sees_its_boundary() -> None:
    s = scan((0.0, 0.0, 0.0), [Point(0, 0).buffer(5.0, quad_segs=64)])
    assert np.allclose(s.ranges, 5.0, atol=0.01)


def _shapely_ranges(pose: tuple, obstacles: list[Polygon], s: Scan) -> np.ndarray:
    x, y, _ = pose
    r = s.params.range
    rays = [LineString([(x, y), (x + r * np.cos(a), y + r * np.sin(a))]) for a in s.angles]
    if not obstacles:
        return np.full(len(rays), r)
    boundary = shapely.union_all([o.boundary for o in obstacles])
    hits = shapely.intersection(rays, boundary)
    d = shapely.distance(Point(x, y), hits)
    return np.where(shapely.is_empty(hits), r, np.minimum(d, r))


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**31),
    n=st.integers(0, 15),
    x=st.floats(-5e3, 5e3),
    y=st.floats(-5e3, 5e3),
    heading=st.floats(-4.0, 4.0),
    fov=st.sampled_from([90.0, 180.0, 270.0, 360.0]),
)
def test_ranges_match_shapely_ray_casting(
    seed: int, n: int, x: float, y: float, heading: float, fov: float
) -> None:
    pose = (x, y, heading)
    obstacles = random_field(seed, n, pose)
    s = Lidar(LidarParams(fov_deg=fov)).scan(pose, ObstacleSet.from_polygons(obstacles))
    assert np.allclose(s.ranges, _shapely_ranges(pose, obstacles, s), atol=1e-7)
    assert np.array_equal(s.hit, s.ranges < s.params.range)


@pytest.mark.parametrize("pose", [(np.nan, 0, 0), (0, 0, np.inf), (0, 0), "abc"])
def test_bad_pose_is_refused(pose: object) -> None:
    with pytest.raises(ValueError, match="pose"):
        scan(pose, [])  # type: ignore[arg-type]


def test_empty_obstacle_is_refused() -> None:
    with pytest.raises(ValueError, match="empty"):
        scan((0, 0, 0), [Polygon()])


def test_scan_with_nan_ranges_is_refused() -> None:
    a = np.linspace(-1, 1, 5)
    with pytest.raises(ValueError, match="NaN"):
        Scan(0.0, 0.0, 0.0, a, np.array([1.0, np.nan, 2.0, 3.0, 4.0]), np.ones(5, bool))


def test_scan_rejects_inconsistent_arrays() -> None:
    a = np.linspace(-1, 1, 5)
    with pytest.raises(ValueError, match="one length"):
        Scan(0.0, 0.0, 0.0, a, np.ones(4), np.ones(5, bool))
    with pytest.raises(ValueError, match="full range"):
        Scan(0.0, 0.0, 0.0, a, np.ones(5), np.zeros(5, bool))
    with pytest.raises(ValueError, match=r"\[0, 100"):
        Scan(0.0, 0.0, 0.0, a, np.full(5, 120.0), np.zeros(5, bool))


def test_scan_arrays_are_read_only() -> None:
    s = scan((0, 0, 0), [box((10, 0), 2, 2)])
    with pytest.raises(ValueError):
        s.ranges[0] = 1.0


@pytest.mark.parametrize(
    "kwargs", [{"range": 0.0}, {"resolution_deg": 0.0}, {"fov_deg": 400.0}, {"range": np.nan}]
)
def test_bad_lidar_params_are_refused(kwargs: dict) -> None:
    with pytest.raises(ValueError, match="LidarParams"):
        LidarParams(**kwargs)
