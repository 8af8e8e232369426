"""Obstacle helpers: shapes from geometry, clear errors for bad input."""

import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from agv_core.sensing import box, circle, obstacle_edges, polygon, validate_obstacles


def test_polygon_keeps_the_shape_in_either_orientation() -> None:
    square = [(0, 0), (4, 0), (4, 4), (0, 4)]
    assert polygon(square).area == pytest.approx(16.0)
    assert polygon(square[::-1]).area == pytest.approx(16.0)
    assert polygon([*square, square[0]]).area == pytest.approx(16.0)


def test_concave_polygon_is_accepted() -> None:
    ell = polygon([(0, 0), (3, 0), (3, 1), (1, 1), (1, 3), (0, 3)])
    assert ell.area == pytest.approx(5.0)
    assert not ell.equals(ell.convex_hull)


@pytest.mark.parametrize(
    ("vertices", "message"),
    [
        ([], "empty"),
        ([(0, 0), (1, 1)], "at least 3"),
        ([(0, 0), (1, 0), (1, 0), (0, 0)], "at least 3"),
        ([(0, 0), (1, 0), (float("nan"), 1)], "NaN"),
        ([(0, 0), (1, 1), (2, 2)], "collinear"),
        ([(0, 0), (2, 2), (2, 0), (0, 2)], "invalid"),
        ([(0, 0, 0), (1, 0, 0), (0, 1, 0)], "shape"),
    ],
)
def test_polygon_rejects_bad_vertices(vertices: list, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        polygon(vertices)


def test_circle_contains_the_true_circle_with_tangent_edges() -> None:
    c = circle((10.0, -5.0), 3.0, n=16)
    assert len(c.exterior.coords) - 1 == 16
    assert c.contains(Point(10.0, -5.0).buffer(3.0 - 1e-9, quad_segs=64))
    # every edge is tangent to the circle: its distance from the centre is the radius
    assert c.exterior.distance(Point(10.0, -5.0)) == pytest.approx(3.0)
    assert c.area == pytest.approx(16 * 3.0**2 * np.tan(np.pi / 16))


@pytest.mark.parametrize(
    ("args", "message"),
    [(((0, 0), 0.0), "radius"), (((0, 0), -1.0), "radius"), (((np.nan, 0), 1.0), "NaN")],
)
def test_circle_rejects_bad_input(args: tuple, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        circle(*args)


def test_circle_rejects_too_few_vertices() -> None:
    with pytest.raises(ValueError, match="n"):
        circle((0, 0), 1.0, n=2)


def test_box_has_its_length_along_the_angle() -> None:
    b = box((1.0, 2.0), 10.0, 2.0, np.pi / 2)
    minx, miny, maxx, maxy = b.bounds
    assert (maxx - minx, maxy - miny) == pytest.approx((2.0, 10.0))
    assert b.centroid.coords[0] == pytest.approx((1.0, 2.0))


def test_validate_obstacles_names_the_bad_one() -> None:
    good = box((0, 0), 1, 1)
    with pytest.raises(ValueError, match="obstacle 1: empty"):
        validate_obstacles([good, Polygon()])
    with pytest.raises(ValueError, match="obstacle 0: expected a shapely Polygon"):
        validate_obstacles([[(0, 0), (1, 0), (0, 1)]])


def test_obstacle_edges_include_holes() -> None:
    ring = Polygon([(-5, -5), (5, -5), (5, 5), (-5, 5)], [[(-1, -1), (1, -1), (1, 1), (-1, 1)]])
    edges = obstacle_edges([ring, box((20, 0), 2, 2)])
    assert edges.shape == (12, 4)
    assert obstacle_edges([]).shape == (0, 4)
