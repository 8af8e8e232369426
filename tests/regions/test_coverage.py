"""How much of the safe area the sub-regions cover (paper section 2), against two references.

- The *knowable* safe area (``fields.knowable_area``): in range, in view (dense shapely ray
  casting, 0.05 deg) and at least the margin from the seen obstacle surfaces and from the
  shadow edges. Over random fields and poses (those of test_properties.py) the sub-regions
  cover at least 80 % of it whenever it exceeds 50 m^2 (a truck boxed in closely has nothing to
  cover). In 4000 random fields the worst share was 0.85.
- The area in range, in view and at least the margin from the obstacles themselves: at least
  80 % in 40 fixed random fields of 10-20 obstacles with the default LIDAR and no obstacle
  within 10 m (median at least 90 %). Not in every field, and no processor can do that while it
  keeps the margin from every seen obstacle: the hidden part of a seen obstacle may run along a
  shadow edge without changing the scan. The twin fields below prove it. In random fields the
  knowable area itself is under 80 % of this one in 2 of 4000 (worst 0.78).
"""

import numpy as np
import shapely
from hypothesis import HealthCheck, given, settings
from shapely.geometry import Polygon

from agv_core.regions import SafeRegion, process
from agv_core.sensing import Scan, scan
from agv_core.sim.clutter import random_field
from tests.regions.fields import arc_wall, knowable_area, to_world, visible_area
from tests.regions.test_properties import MARGIN_TOL, check_in_range_seen_and_clear, scenes
from tests.regions.truck import SETTINGS

POSE = (120.0, -40.0, 0.7)


def _covered(region: SafeRegion) -> Polygon:
    return shapely.union_all([Polygon(sub.vertices) for sub in region.sub_regions], grid_size=1e-6)


def _share(covered: Polygon, reference: Polygon) -> float:
    return shapely.intersection(covered, reference, grid_size=1e-6).area / reference.area


def _clear_of(view: Polygon, obstacles: list, margin: float) -> Polygon:
    if not obstacles:
        return view
    return view.difference(shapely.union_all(obstacles).buffer(margin, quad_segs=16))


def _view(s: Scan, obstacles: list) -> Polygon:
    return visible_area(s.pose, obstacles, s.params.range, np.deg2rad(s.params.fov_deg))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scene=scenes())
def test_sub_regions_cover_80_percent_of_the_knowable_safe_area(scene: tuple) -> None:
    pose, obstacles, s, region = scene
    fov = np.deg2rad(s.params.fov_deg)
    knowable = knowable_area(pose, obstacles, s.params.range, fov, region.margin)
    if knowable.area > 50.0:
        assert _share(_covered(region), knowable) >= 0.8


def _bench_like_field(seed: int) -> tuple:
    rng = np.random.default_rng(seed)
    pose = (rng.uniform(-1e4, 1e4), rng.uniform(-1e4, 1e4), rng.uniform(-np.pi, np.pi))
    obstacles = random_field(seed, int(rng.integers(10, 21)), pose, clearance=10.0)
    s = scan(pose, obstacles)
    return obstacles, s, process(s, SETTINGS)


def test_sub_regions_cover_80_percent_of_the_area_clear_of_the_obstacles_in_typical_fields() -> (
    None
):
    """40 random fields of 10-20 obstacles, as in bench/regions.py, with the default LIDAR."""
    ratios = []
    for seed in range(40):
        obstacles, s, region = _bench_like_field(seed)
        reference = _clear_of(_view(s, obstacles), obstacles, region.margin)
        ratios.append(_share(_covered(region), reference))
    assert min(ratios) >= 0.8
    assert np.median(ratios) >= 0.9


def _walls(depth: float) -> list:
    """Six gaps of 8 deg in a ring of walls 15 m ahead, each wall reaching ``depth`` beyond."""
    width = (180.0 - 6 * 8.0) / 7
    starts = -90.0 + np.arange(7) * (width + 8.0)
    return to_world([arc_wall(15.0, 15.0 + depth, a, a + width) for a in starts], POSE)


def test_no_processor_keeps_the_margin_and_covers_80_percent_clear_of_the_obstacles() -> None:
    """Walls 2 m deep and walls that run on behind their shadow edges to beyond the range give
    the same scan, so the same sub-regions. Kept at the margin (less its tolerance) from the
    long walls, as the processor's are, sub-regions cover at most 65 % of what is clear of the
    short ones by the margin."""
    short, long = _walls(2.0), _walls(100.0)
    s_short, s_long = scan(POSE, short), scan(POSE, long)
    np.testing.assert_array_equal(s_short.ranges, s_long.ranges)
    region = process(s_short, SETTINGS)
    check_in_range_seen_and_clear(region, s_long, long)

    view = _view(s_short, short)
    reference = _clear_of(view, short, region.margin)
    best = _share(_clear_of(view, long, region.margin - MARGIN_TOL), reference)
    assert best < 0.7
    assert _share(_covered(region), reference) <= best + 1e-6
    knowable = knowable_area(POSE, short, s_short.params.range, np.pi, region.margin)
    assert _share(_covered(region), knowable) >= 0.8
