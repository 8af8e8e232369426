"""Sequences of adjacent sub-regions and feasibility of openings (paper Figs. 3-4)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from agv_core.regions.feasibility import reachable
from agv_core.regions.sequences import gaps, rank_sequences, shortest_paths

# a chain 0 - 1 - 2 - 3 - 4 with openings 0, 3, 4 (3 and 4 adjacent: one gap)
CHAIN = ((1,), (0, 2), (1, 3), (2, 4), (3,))


def test_shortest_paths_follow_neighbours() -> None:
    paths = shortest_paths(CHAIN, 2)
    assert paths[0] == (2, 1, 0)
    assert paths[4] == (2, 3, 4)
    assert paths[2] == (2,)


def test_adjacent_openings_form_one_gap() -> None:
    assert gaps([0, 3, 4], CHAIN) == [[0], [3, 4]]


def test_one_sequence_per_gap_to_its_best_feasible_opening() -> None:
    scores = [0.1, 0.0, 0.0, 0.5, 0.9]
    feasible = [True] * 5
    widths = [10.0] * 5
    paths = shortest_paths(CHAIN, 2)
    seqs = rank_sequences(paths, CHAIN, [0, 3, 4], feasible, scores, widths, 2.0, 3)
    assert [s.indices for s in seqs] == [(2, 3, 4), (2, 1, 0)]
    feasible[4] = False
    seqs = rank_sequences(paths, CHAIN, [0, 3, 4], feasible, scores, widths, 2.0, 3)
    assert [s.indices for s in seqs] == [(2, 3), (2, 1, 0)]
    widths[3] = 1.0
    seqs = rank_sequences(paths, CHAIN, [0, 3, 4], feasible, scores, widths, 2.0, 1)
    assert [s.indices for s in seqs] == [(2, 1, 0)]
    assert rank_sequences({}, CHAIN, [0], feasible, scores, widths, 2.0, 3) == ()


def _disks(radius: float, scale: float) -> Polygon:
    return (
        Point(0, radius)
        .buffer(radius * scale, quad_segs=256)
        .union(Point(0, -radius).buffer(radius * scale, quad_segs=256))
    )


@settings(max_examples=60, deadline=None)
@given(
    radius=st.floats(5.0, 150.0),
    angle=st.floats(-np.pi / 2, np.pi / 2),
    span=st.floats(0.01, 0.6),
    near=st.floats(0.0, 60.0),
    depth=st.floats(1.0, 100.0),
)
def test_reachable_matches_the_turning_disks(
    radius: float, angle: float, span: float, near: float, depth: float
) -> None:
    a, b = angle, angle + span
    u = np.array([[np.cos(a), np.sin(a)], [np.cos(b), np.sin(b)]])
    far = near + depth
    quad = np.array([near * u[0], far * u[0], far * u[1], near * u[1]])
    poly = Polygon(quad)
    got = reachable([quad], radius)[0]
    if poly.difference(_disks(radius, 1 + 1e-6)).area > 1e-6:
        assert got
    elif poly.within(_disks(radius, 1 - 1e-6)):
        assert not got
