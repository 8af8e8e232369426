"""A noisy LIDAR: range noise and dropped returns, reproducible from the seed; and the filling of
the holes that dropped returns leave."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import binom

from agv_core.sensing import LidarParams, Scan, box, scan
from agv_core.sensing.dropout import EDGE_RISK, edge_rays, fill_dropouts

WALL = box((21.0, 0.0), 2.0, 400.0)  # a wall along x = 20, seen from the origin facing +x
POSE = (0.0, 0.0, 0.0)
EXACT = scan(POSE, [WALL])


def test_the_same_seed_and_scan_index_give_the_same_scan():
    params = LidarParams(noise_std=0.2, dropout=0.1, seed=5)
    a, b = scan(POSE, [WALL], params, index=3), scan(POSE, [WALL], params, index=3)
    assert np.array_equal(a.ranges, b.ranges) and np.array_equal(a.hit, b.hit)
    for other in (scan(POSE, [WALL], params, index=4), scan(POSE, [WALL], LidarParams(
        noise_std=0.2, dropout=0.1, seed=6), index=3)):  # fmt: skip
        assert not np.array_equal(a.ranges, other.ranges)


def test_range_noise_has_the_asked_standard_deviation_and_no_bias():
    sigma = 0.3
    noisy = scan(POSE, [WALL], LidarParams(noise_std=sigma, seed=1))
    error = (noisy.ranges - EXACT.ranges)[EXACT.hit]
    n = len(error)
    assert n > 200
    assert abs(error.mean()) < 4 * sigma / np.sqrt(n)
    assert error.std() == pytest.approx(sigma, rel=4 / np.sqrt(2 * n))  # 4 standard errors
    assert np.array_equal(noisy.hit, EXACT.hit)


def test_a_share_of_the_returns_is_dropped():
    p = 0.2
    dropped = 0
    for index in range(10):
        noisy = scan(POSE, [WALL], LidarParams(dropout=p, seed=2), index=index)
        assert np.all(noisy.ranges[~noisy.hit] == 100.0)  # a dropped return reads as nothing
        dropped += int((EXACT.hit & ~noisy.hit).sum())
    n = 10 * int(EXACT.hit.sum())
    low, high = binom.ppf([0.0005, 0.9995], n, p)
    assert low <= dropped <= high


def test_noise_never_takes_a_range_out_of_the_sensor_s_span():
    near = box((1.5, 0.0), 1.0, 1.0)  # a box 1 m ahead, 5 m of noise
    noisy = scan(POSE, [near], LidarParams(noise_std=5.0, seed=0))
    assert np.all((noisy.ranges >= 0.0) & (noisy.ranges <= 100.0))


@pytest.mark.parametrize(
    ("field", "value"),
    [("noise_std", -0.1), ("noise_std", float("nan")), ("dropout", 1.0), ("seed", -1),
     ("seed", 1.5), ("seed", True)],
)  # fmt: skip
def test_bad_noise_settings_are_refused_naming_the_field(field, value):
    with pytest.raises(ValueError, match=f"LidarParams.{field}"):
        LidarParams(**{field: value})


def test_edge_rays_cover_a_run_of_dropped_returns_but_for_edge_risk():
    for p in (0.01, 0.05, 0.2, 0.5):
        m = edge_rays(p)
        assert p ** (m + 1) < EDGE_RISK <= p**m  # the fewest such m
    assert edge_rays(0.0) == 0


def _with_misses(base: Scan, misses) -> Scan:
    hit = base.hit.copy()
    hit[list(misses)] = False
    ranges = np.where(hit, base.ranges, base.params.range)
    return Scan(base.x, base.y, base.heading, base.angles, ranges, hit, base.params)


def test_a_dropped_return_on_a_wall_is_filled():
    holed = _with_misses(EXACT, [180, 181])  # straight ahead: a 0.35 m slit in a wall 20 m away
    filled = fill_dropouts(holed, max_gap=3.2)
    assert filled.hit[180] and filled.hit[181]
    assert filled.ranges[180] == min(EXACT.ranges[179], EXACT.ranges[182])


def test_a_gap_the_truck_fits_through_stays_open_narrowed_at_its_edges():
    left, right = box((21.0, 55.0), 2.0, 90.0), box((21.0, -55.0), 2.0, 90.0)  # 20 m gap
    params = LidarParams(dropout=0.05)
    seen = scan(POSE, [left, right], LidarParams())
    seen = Scan(seen.x, seen.y, seen.heading, seen.angles, seen.ranges, seen.hit, params)
    filled = fill_dropouts(seen, max_gap=3.2)
    m = edge_rays(0.05)
    gap = np.flatnonzero(~seen.hit & (np.abs(seen.angles) < np.pi / 4))
    assert np.all(filled.hit[gap[:m]]) and np.all(filled.hit[gap[-m:]])
    assert not filled.hit[gap[m:-m]].any()  # the rest of the gap stays open


@settings(max_examples=60, deadline=None)
@given(st.lists(st.booleans(), min_size=361, max_size=361), st.floats(0.0, 0.9))
def test_filling_only_adds_returns_and_only_shortens_ranges(mask, p):
    params = LidarParams(dropout=p)
    holed = _with_misses(EXACT, np.flatnonzero(np.array(mask)))
    holed = Scan(holed.x, holed.y, holed.heading, holed.angles, holed.ranges, holed.hit, params)
    filled = fill_dropouts(holed, max_gap=3.2)
    assert np.all(filled.hit >= holed.hit)
    assert np.all(filled.ranges <= holed.ranges)
    assert np.array_equal(filled.ranges[holed.hit], holed.ranges[holed.hit])
