"""The corridor round a corner (regions/turn_corridor.py): an L of two 6 m wide arms, up x in
[-3, 3] to y = 3 and east along y in [-3, 3], against hand-computed geometry, and random Ls."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon, box

from agv_core.regions.turn_corridor import (
    CLEARANCE,
    corridor,
    reflex_vertices,
    shortest_path,
)


def ell(width: float = 6.0, south: float = 30.0, east: float = 30.0) -> Polygon:
    """An L: the arm from y = -south up to the cross arm, the cross arm to x = east."""
    h = width / 2
    return shapely.union(box(-h, -south, h, h), box(-h, -h, east, h)).normalize()


def test_the_inner_corner_is_the_one_reflex_vertex():
    np.testing.assert_allclose(reflex_vertices(ell()), [[3.0, -3.0]])
    with_hole = Polygon(box(0, 0, 10, 10).exterior, [box(4, 4, 6, 6).exterior.coords[::-1]])
    assert sorted(map(tuple, reflex_vertices(with_hole))) == [(4, 4), (4, 6), (6, 4), (6, 6)]


def test_the_shortest_path_bends_round_the_inner_corner():
    path = shortest_path(ell(), np.array([0.0, -20.0]), np.array([20.0, 0.0]))
    np.testing.assert_allclose(path, [[0, -20], [3, -3], [20, 0]])
    straight = shortest_path(ell(), np.array([0.0, -20.0]), np.array([0.0, 2.0]))
    np.testing.assert_allclose(straight, [[0, -20], [0, 2]])


def test_no_path_to_a_point_outside():
    separate = shapely.union(box(0, 0, 1, 1), box(5, 0, 6, 1))
    assert shortest_path(separate, np.array([0.5, 0.5]), np.array([5.5, 0.5])) is None


def test_the_corridor_round_the_corner():
    """1 m inside the L its inner corner is an arc of radius 1 round (3, -3); simplified, the
    path from (0, -20) to (20, 0) bends once, at the arc point farthest from the line between
    them: (3 - 1/sqrt 2, -3 + 1/sqrt 2). One rectangle per segment."""
    subs = corridor(ell(), (0.0, -20.0), (20.0, 0.0), first_index=7)
    assert [s.index for s in subs] == [7, 8]
    assert subs[0].neighbours == (8,) and subs[1].neighbours == (7,)
    assert all(s.kind == "triangle" and s.n_lines == 4 for s in subs)
    bend = np.array([3.0 - 1.0 / math.sqrt(2.0), -3.0 + 1.0 / math.sqrt(2.0)])
    up, east = subs
    along = (bend - [0.0, -20.0]) / np.hypot(*(bend - [0.0, -20.0]))
    np.testing.assert_allclose([up.A[0], up.B[0]], along)  # its first row faces along the path
    for sub, point in [(up, (0.0, -20.0)), (up, bend), (east, bend), (east, (20.0, 0.0))]:
        assert Polygon(sub.vertices).distance(Point(point)) < 1e-6
    # grown out to the arm's west edge, and no farther than the L
    assert up.vertices[:, 0].min() == pytest.approx(-3.0, abs=1e-3)
    assert all(ell().buffer(1e-5).covers(Polygon(s.vertices)) for s in subs)


def test_no_corridor_without_room():
    assert corridor(Polygon(), (0, 0), (10, 0), 0) == ()
    thin = box(0, -0.5, 50, 0.5)  # narrower than twice the clearance
    assert corridor(thin, (0, 0), (40, 0), 0) == ()
    assert corridor(ell(), (0.0, -20.0), (0.0, -19.0), 0) == ()  # target 1 m ahead


def _rows_hold(sub, points: np.ndarray) -> np.ndarray:
    return np.all(np.outer(points[:, 0], sub.A) + np.outer(points[:, 1], sub.B)
                  <= sub.C + 1e-9, axis=1)  # fmt: skip


@settings(max_examples=40, deadline=None)
@given(
    width=st.floats(2.5, 10.0),  # wider than twice CLEARANCE: some corridor always fits
    south=st.floats(15.0, 60.0),
    east=st.floats(15.0, 60.0),
    start=st.floats(0.2, 0.9),
    lateral=st.floats(-0.4, 0.4),
)
def test_every_rectangle_lies_in_the_area_and_overlaps_the_next(width, south, east, start, lateral):
    area = ell(width, south, east)
    h = width / 2
    truck = (lateral * width, -south * start)
    subs = corridor(area, truck, (east - 1.0, 0.0), first_index=0)
    assert 1 <= len(subs) <= 4
    grown = area.buffer(1e-5)
    for sub in subs:
        rect = Polygon(sub.vertices)
        assert grown.covers(rect)
        assert np.all(_rows_hold(sub, sub.vertices))  # the rows are the rectangle's sides
        assert np.allclose(np.hypot(sub.A, sub.B), 1.0)
    for a, b in itertools.pairwise(subs):
        assert Polygon(a.vertices).intersection(Polygon(b.vertices)).area > 0.0
    # the first begins where the truck is, or as near to it as CLEARANCE inside the area allows
    first = Polygon(subs[0].vertices)
    assert first.distance(Point(truck)) <= max(0.0, abs(truck[0]) - (h - CLEARANCE)) + 1e-6
    assert math.isfinite(first.area) and first.area > 0.0
