"""Piecewise-linear tables as ramp sums, so one expression serves numpy and CasADi."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from agv_core.vehicle.backend import ops


def piecewise_linear(x: Any, xs: Sequence[float], ys: Sequence[float]) -> Any:
    """Interpolate the table (xs, ys) at x, holding the end values outside [xs[0], xs[-1]]."""
    m = ops(x)
    slopes = [(y1 - y0) / (x1 - x0) for x0, x1, y0, y1 in zip(xs, xs[1:], ys, ys[1:], strict=False)]
    xc = m.fmin(m.fmax(x, xs[0]), xs[-1])
    y = ys[0] + slopes[0] * (xc - xs[0])
    for k in range(1, len(slopes)):
        y = y + (slopes[k] - slopes[k - 1]) * m.fmax(0.0, xc - xs[k])
    return y
