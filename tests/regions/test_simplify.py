"""Line simplification of the scan (paper section 2, Fig. 2b)."""

import numpy as np
import shapely
from shapely.geometry import LineString

from agv_core.regions import process
from agv_core.sensing import box, circle, scan
from tests.regions.fields import arc_wall, to_world
from tests.regions.truck import SETTINGS

POSE = (-250.0, 40.0, -1.1)


def _lines(local: list) -> tuple:
    s = scan(POSE, to_world(local, POSE))
    return s, process(s, SETTINGS).lines


def _returns_within_tolerance(s, lines) -> None:
    """Every return lies within the tolerance, plus the distance it is pulled in by
    ((1/2 + steep_factor) ray spacings), of a simplified line."""
    settings = SETTINGS
    pull = (0.5 + settings.steep_factor) * np.sin(np.deg2rad(s.params.resolution_deg))
    geoms = shapely.union_all([LineString(line) for line in lines if len(line) > 1])
    for p, r in zip(s.points[s.hit], s.ranges[s.hit], strict=True):
        assert geoms.distance(shapely.Point(p)) <= settings.simplify_tol + r * pull + 1e-9


def test_straight_wall_becomes_one_straight_line() -> None:
    s, lines = _lines([box((30.0, 0.0), 0.2, 30.0)])
    assert len(lines) == 1
    # the face (plus a short extension to the next ray at each end) along x = 29.9 ahead
    c, si = np.cos(POSE[2]), np.sin(POSE[2])
    ahead = (lines[0] - np.array(POSE[:2])) @ np.array([c, si])
    assert len(lines[0]) <= 5
    assert np.all(np.abs(ahead - 29.9) < 29.9 * 3 * np.deg2rad(0.5) + 0.2)
    _returns_within_tolerance(s, lines)


def test_a_jump_between_returns_starts_a_new_obstacle() -> None:
    s, lines = _lines([box((30.0, 8.0), 1.0, 12.0), box((60.0, -8.0), 1.0, 12.0)])
    assert len(lines) == 2
    _returns_within_tolerance(s, lines)


def test_a_round_obstacle_needs_several_segments_within_the_tolerance() -> None:
    # returns at grazing incidence near the circle's silhouette jump apart (short runs)
    s, lines = _lines([circle((25.0, 0.0), 8.0, n=64), arc_wall(80, 82, -60, 60)])
    assert len(lines) >= 2
    assert max(len(line) for line in lines) > 4
    _returns_within_tolerance(s, lines)
