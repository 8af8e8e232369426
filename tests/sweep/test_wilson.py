"""The 95 % Wilson score interval against hand calculations."""

import pytest

from app.sweep.stats import wilson

# Hand calculation for 8 of 10 with z = 1.96: z^2/n = 0.38415, centre = (0.8 + 0.19207)/1.38415
# = 0.71674, half = 1.95996/1.38415 * sqrt(0.016 + 0.0096037) = 0.22658.
HAND = [
    (8, 10, 0.490, 0.943),
    (0, 10, 0.000, 0.278),  # centre = half = 0.19207/1.38415 = 0.13876
    (10, 10, 0.722, 1.000),
    (5, 10, 0.237, 0.763),  # centre 0.5, half = 1.41600 * sqrt(0.025 + 0.0096037) = 0.26338
    (50, 100, 0.404, 0.596),
]


@pytest.mark.parametrize(("k", "n", "low", "high"), HAND)
def test_wilson_matches_hand_calculation(k, n, low, high):
    lo, hi = wilson(k, n)
    assert lo == pytest.approx(low, abs=5e-4)
    assert hi == pytest.approx(high, abs=5e-4)


def test_wilson_is_symmetric_and_contains_the_rate():
    for n in (1, 7, 40, 100):
        for k in range(n + 1):
            lo, hi = wilson(k, n)
            assert 0.0 <= lo <= k / n <= hi <= 1.0
            mirror = wilson(n - k, n)
            assert mirror == pytest.approx((1.0 - hi, 1.0 - lo), abs=1e-12)


def test_no_runs_give_the_whole_interval_and_bad_counts_are_refused():
    assert wilson(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError):
        wilson(3, 2)
    with pytest.raises(ValueError):
        wilson(-1, 5)
