"""Speed-dependent acceleration limits, paper Eq. (24)-(25)."""

from __future__ import annotations

from typing import Any

import numpy as np

from agv_core.vehicle.params import AccelEnvelope


def _cubic(c: tuple[float, float, float, float], U: Any) -> Any:
    return ((c[0] * U + c[1]) * U + c[2]) * U + c[3]


def a_x_max(U: Any, env: AccelEnvelope) -> Any:
    """Largest longitudinal acceleration at speed U: c1 U^3 + c2 U^2 + c3 U + c4, Eq. (24)."""
    return _cubic(env.c_max, U)


def a_x_min(U: Any, env: AccelEnvelope) -> Any:
    """Largest deceleration (negative) at speed U: c5 U^3 + c6 U^2 + c7 U + c8, Eq. (25)."""
    return _cubic(env.c_min, U)


def stopping_distance(U0: float, env: AccelEnvelope, steps: int = 2000) -> float:
    """Distance [m] to brake from U0 to rest at a_x,min (Eq. 25) all the way, without a jerk
    ramp: the integral of U / |a_x,min(U)| dU from 0 to U0 (trapezoidal rule)."""
    if U0 <= 0.0:
        return 0.0
    U = np.linspace(0.0, U0, steps + 1)
    f = U / np.abs(a_x_min(U, env))
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(U)))
