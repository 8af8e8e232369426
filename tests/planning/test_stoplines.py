"""The stopping distance a pocket's far lines keep, weighted by how squarely the truck heads at
them (``agv_core.planning.stoplines``)."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from agv_core.planning.stoplines import heading_weights


def _row(angle: float, c: float) -> list[float]:
    return [math.cos(angle), math.sin(angle), c]


def test_square_ahead_full_along_the_way_none_padding_none():
    psi = 0.3
    rows = np.array(
        [_row(psi, 20.0), _row(psi + math.pi / 2, 1.0), _row(psi + math.pi / 3, 5.0),
         _row(psi + math.pi, 3.0), [0.0, 0.0, 0.0]]
    )  # fmt: skip
    w = heading_weights(np.array([1.0, 1.0, 1.0, 1.0, 0.0]), rows, psi)
    assert w == pytest.approx([1.0, 0.0, 0.5, 0.0, 0.0], abs=1e-12)
    assert heading_weights(np.zeros(5), rows, psi) == pytest.approx(np.zeros(5))


@given(
    psi=st.floats(-math.pi, math.pi),
    normal=st.floats(-math.pi, math.pi),
    c=st.floats(1.0, 100.0),
    d=st.floats(0.0, 50.0),
    x=st.floats(-100.0, 100.0),
    y=st.floats(-100.0, 100.0),
)
def test_an_end_that_keeps_the_weighted_row_stops_before_the_line_braking_straight_on(
    psi, normal, c, d, x, y
):
    """If the end p keeps n . p <= c - w d, the truck braking straight on for d metres along
    its heading ends at p + d u, still before the line."""
    row = np.array([_row(normal, c)])
    w = float(heading_weights(np.ones(1), row, psi)[0])
    n, u, p = row[0, :2], np.array([math.cos(psi), math.sin(psi)]), np.array([x, y])
    if n @ p <= c - w * d:
        assert n @ (p + d * u) <= c + 1e-9
