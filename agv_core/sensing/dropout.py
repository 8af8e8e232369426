"""Closing the holes that dropped returns leave in a scan.

A ray that returns nothing reads as free space out to the full range, so one dropped return on
a wall opens a slit through it. A run of rays without a return, between two returns closer to
each other than ``max_gap``, is too narrow for the truck whatever lies behind it: such a run is
read as a return at the nearer of its two neighbours' ranges. Wider runs stay open, so a real
gap the truck fits through is never closed; but the returns next to them may have been dropped
too, at an obstacle's silhouette edge, where the obstacle would then look shorter by a ray
spacing per dropped return. So each wider run is narrowed on both sides by the number of rays
``edge_rays(dropout)`` that a run of dropped returns exceeds with probability below
``EDGE_RISK``, read as returns at the neighbour's range.
"""

from __future__ import annotations

import math

import numpy as np

from agv_core.sensing.lidar import Scan

__all__ = ["EDGE_RISK", "edge_rays", "fill_dropouts"]

EDGE_RISK = 1e-3  # chance that more than edge_rays returns in a row at one edge were dropped


def edge_rays(dropout: float) -> int:
    """Fewest m with dropout**(m + 1) < EDGE_RISK: rays a run is narrowed by at each side."""
    if dropout <= 0.0:
        return 0
    return max(0, math.ceil(math.log(EDGE_RISK) / math.log(dropout)) - 1)


def _runs(hit: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) ray index of every run of rays without a return."""
    misses = np.flatnonzero(~hit)
    if len(misses) == 0:
        return []
    breaks = np.flatnonzero(np.diff(misses) > 1)
    firsts = np.concatenate(([misses[0]], misses[breaks + 1]))
    lasts = np.concatenate((misses[breaks], [misses[-1]]))
    return list(zip(firsts.tolist(), lasts.tolist(), strict=True))


def fill_dropouts(scan: Scan, max_gap: float) -> Scan:
    """The scan with every no-return run narrower than ``max_gap`` (m) filled and every other
    one narrowed at its ends by ``edge_rays`` (module doc)."""
    points, n = scan.points, len(scan.hit)
    ranges, hit = scan.ranges.copy(), scan.hit.copy()
    m = edge_rays(scan.params.dropout)
    for first, last in _runs(scan.hit):
        left, right = first - 1, last + 1
        inside = left >= 0 and right < n
        if inside and np.hypot(*(points[right] - points[left])) < max_gap:
            ranges[first : last + 1] = min(ranges[left], ranges[right])
            hit[first : last + 1] = True
            continue
        k = min(m, (last - first + 1) // 2) if inside else min(m, last - first + 1)
        if left >= 0:
            ranges[first : first + k], hit[first : first + k] = ranges[left], True
        if right < n:
            ranges[last - k + 1 : last + 1], hit[last - k + 1 : last + 1] = ranges[right], True
    return Scan(scan.x, scan.y, scan.heading, scan.angles, ranges, hit, scan.params)
