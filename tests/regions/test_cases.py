"""Hand-made fields with answers known from geometry (paper section 2, Figs. 3-4)."""

from dataclasses import replace

import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from agv_core.regions import SafeRegion, process
from agv_core.regions.processor import safe_area
from agv_core.sensing import LidarParams, Scan, box, circle, scan
from tests.regions.fields import arc_wall, local_angle, to_world
from tests.regions.truck import SETTINGS

POSE = (3520.0, -1270.0, 2.2)  # anywhere in the world, any heading


def _region(local_obstacles: list[Polygon], pose=POSE, **kwargs) -> tuple[SafeRegion, list]:
    obstacles = to_world(local_obstacles, pose)
    kwargs.setdefault("settings", SETTINGS)
    return process(scan(pose, obstacles), **kwargs), obstacles


def _ahead(pose, distance: float, angle_deg: float = 0.0) -> Point:
    a = pose[2] + np.deg2rad(angle_deg)
    return Point(pose[0] + distance * np.cos(a), pose[1] + distance * np.sin(a))


def _opening_angle(region: SafeRegion, index: int, pose=POSE) -> float:
    return local_angle(region.sub_regions[index].centroid, pose)


def test_empty_field_gives_openings_only_and_a_straight_ahead_sequence() -> None:
    region, _ = _region([], speed=20.0)
    assert region.sub_regions
    assert all(s.kind == "opening" for s in region.sub_regions)
    first = region.sub_regions[region.first]
    assert Polygon(first.vertices).contains(_ahead(POSE, 50.0))
    assert len(region.sequences) == 1
    assert region.sequences[0].indices == (region.first,)
    # the openings fill the half disk of the range, up to 15 deg chords (98.9 % of it)
    area = sum(s.area for s in region.sub_regions)
    half_disk = np.pi * 100.0**2 / 2
    assert 0.97 * half_disk < area <= half_disk
    assert all(s.feasible for s in region.sub_regions if abs(local_angle(s.centroid, POSE)) < 30)


def test_wall_ahead_with_gaps_gives_one_sequence_per_side() -> None:
    # wall across the heading at 40 m spans +-20.6 deg; side walls from 35 deg outwards
    wall = box((40.0, 0.0), 2.0, 30.0)
    left, right = arc_wall(45, 48, 35, 100), arc_wall(45, 48, -100, -35)
    region, _ = _region([wall, left, right], speed=10.0)
    first = region.sub_regions[region.first]
    assert first.kind == "triangle"
    assert Polygon(first.vertices).contains(_ahead(POSE, 20.0))
    assert len(region.sequences) == 2
    ends = sorted(_opening_angle(region, s.opening) for s in region.sequences)
    assert -36.0 < ends[0] < -20.0
    assert 20.0 < ends[1] < 36.0
    for seq in region.sequences:
        assert seq.indices[0] == region.first
        assert region.sub_regions[seq.opening].kind == "opening"


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_the_goal_side_ranks_first(side: float) -> None:
    wall = box((40.0, 0.0), 2.0, 30.0)
    local = [wall, arc_wall(45, 48, 35, 100), arc_wall(45, 48, -100, -35)]
    goal_local = np.array([60.0, side * 150.0])
    c, s = np.cos(POSE[2]), np.sin(POSE[2])
    goal = np.array(POSE[:2]) + np.array([[c, -s], [s, c]]) @ goal_local
    region, _ = _region(local, goal=goal, speed=10.0)
    best = region.sequences[0]
    assert np.sign(_opening_angle(region, best.opening)) == side
    assert best.score > region.sequences[1].score


def test_boxed_in_truck_has_no_feasible_opening() -> None:
    ring = Point(0, 0).buffer(25.0, quad_segs=32).difference(Point(0, 0).buffer(20.0, quad_segs=32))
    region, _ = _region([ring], speed=20.0)
    assert region.first is not None
    assert region.openings == ()
    assert region.feasible_openings == ()
    assert region.sequences == ()


def test_truck_squeezed_inside_its_margin_gets_an_empty_region() -> None:
    ring = Point(0, 0).buffer(6.0, quad_segs=32).difference(Point(0, 0).buffer(1.5, quad_segs=32))
    region, _ = _region([ring], speed=20.0)
    assert region.sub_regions == ()
    assert region.first is None
    assert region.sequences == ()


def _turning_disks(pose, radius: float, scale: float) -> Polygon:
    left = _ahead(pose, radius, 90.0).buffer(radius * scale, quad_segs=256)
    right = _ahead(pose, radius, -90.0).buffer(radius * scale, quad_segs=256)
    return left.union(right)


def test_opening_beyond_the_turning_circle_is_infeasible_at_speed_only() -> None:
    # the only gap is 60..80 deg to the left, 30 m away
    walls = [arc_wall(30, 32, -100, 60), arc_wall(30, 32, 80, 100)]
    settings = SETTINGS
    fast, _ = _region(walls, speed=20.0)
    slow, _ = _region(walls, speed=5.0)
    r_fast, r_slow = settings.turning_radius(20.0), settings.turning_radius(5.0)
    assert fast.openings and slow.openings
    covering = _turning_disks(POSE, r_fast, 1.0 + 1e-3)
    for i in fast.openings:
        sub = fast.sub_regions[i]
        assert 58.0 < _opening_angle(fast, i) < 82.0
        assert Polygon(sub.vertices).within(covering)  # inside the turning circle at 20 m/s
        assert not sub.feasible
    assert fast.sequences == ()
    small = _turning_disks(POSE, r_slow, 1.0)
    for i in slow.openings:
        sub = slow.sub_regions[i]
        assert Polygon(sub.vertices).difference(small).area > 1.0
        assert sub.feasible
    assert slow.sequences
    assert 58.0 < _opening_angle(slow, slow.sequences[0].opening) < 82.0


def test_an_opening_out_of_the_turning_circles_is_out_of_reach_behind_a_near_wall() -> None:
    # A wall 24 m ahead spans +-35 deg; beyond its ends the openings reach 94 m at 36 deg, outside
    # the 80 m turning circles of 20 m/s, but turning there would take the truck through the
    # wall: even braking as hard as the envelope allows, no braking turn is 35 deg off the
    # heading by the time it is 23 m ahead, where the margin of the wall begins.
    wall = box((25.0, 0.0), 2.0, 34.0)
    fast, _ = _region([wall], speed=20.0)
    slow, _ = _region([wall], speed=5.0)
    covering = _turning_disks(POSE, SETTINGS.turning_radius(20.0), 1.0)
    side = [i for i in fast.openings if 35.0 < abs(_opening_angle(fast, i)) < 40.0]
    assert side and all(Polygon(fast.sub_regions[i].vertices).difference(covering).area > 1.0
                        for i in side)  # fmt: skip
    assert not any(fast.sub_regions[i].feasible for i in side)
    assert fast.sequences == ()
    assert len(slow.sequences) == 2
    ends = sorted(_opening_angle(slow, q.opening) for q in slow.sequences)
    assert ends[0] < -35.0 and ends[1] > 35.0


def test_result_does_not_depend_on_where_the_field_is() -> None:
    local = [box((35, 8), 12, 3, 0.4), circle((60, -20), 6), arc_wall(70, 74, 20, 60)]
    a, _ = _region(local, pose=(0.0, 0.0, 0.0), speed=12.0)
    b, _ = _region(local, pose=(-8123.4, 5017.9, -2.9), speed=12.0)
    assert len(a.sub_regions) == len(b.sub_regions)
    assert sorted(s.area for s in a.sub_regions) == pytest.approx(
        sorted(s.area for s in b.sub_regions), rel=1e-6, abs=1e-6
    )
    assert [len(s) for s in a.sequences] == [len(s) for s in b.sequences]
    assert [s.score for s in a.sequences] == pytest.approx([s.score for s in b.sequences])


def test_max_sequences_caps_the_sequences() -> None:
    local = [circle((40, 40 * k), 4) for k in (-1.5, -0.5, 0.5, 1.5)]
    many, _ = _region(local, speed=3.0)
    assert len(many.sequences) == 3
    one, _ = _region(local, speed=3.0, settings=replace(SETTINGS, max_sequences=1))
    assert one.sequences == many.sequences[:1]
    scores = [s.score for s in many.sequences]
    assert scores == sorted(scores, reverse=True)


def test_bad_inputs_are_refused_with_a_clear_message() -> None:
    s = scan(POSE, [])
    with pytest.raises(ValueError, match="goal"):
        process(s, SETTINGS, goal=(np.nan, 1.0))
    with pytest.raises(ValueError, match="speed"):
        process(s, SETTINGS, speed=np.nan)
    with pytest.raises(ValueError, match="Scan"):
        process("not a scan", SETTINGS)  # type: ignore[arg-type]


def test_empty_scan_is_not_an_error() -> None:
    empty = Scan(1.0, 2.0, 0.5, np.empty(0), np.empty(0), np.empty(0, bool))
    region = process(empty, SETTINGS)
    assert region.sub_regions == () and region.first is None and region.sequences == ()


def test_full_circle_lidar_sees_behind() -> None:
    region = process(scan(POSE, [], LidarParams(fov_deg=360.0)), SETTINGS)
    behind = _ahead(POSE, 50.0, 180.0)
    assert any(Polygon(s.vertices).contains(behind) for s in region.sub_regions)
    assert region.sequences[0].indices == (region.first,)


def test_the_safe_area_is_the_union_of_the_sub_regions_in_world_coordinates() -> None:
    """``safe_area`` is what ``process`` partitions: a box 30 m ahead leaves it margin short of
    the box's face, and every sub-region lies in it."""
    local = [box((32.0, 0.0), 4.0, 4.0)]
    region, obstacles = _region(local, speed=20.0)
    area = safe_area(scan(POSE, obstacles), SETTINGS)
    assert not area.intersects(obstacles[0].buffer(SETTINGS.margin - 0.05))
    assert area.contains(_ahead(POSE, 10.0))
    for sub in region.sub_regions:
        assert area.buffer(1e-6).contains(Polygon(sub.vertices))
