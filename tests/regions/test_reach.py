"""The reach test's braking turns (regions.feasibility): speed profile, lift-off grip, curl-up."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from agv_core.regions import process
from agv_core.regions.feasibility import bounding, braking_speeds, turns_reach
from agv_core.sensing import box, scan
from agv_core.vehicle.loads import tire_loads
from agv_core.vehicle.params import VehicleParams
from tests.regions.fields import to_world
from tests.regions.truck import SETTINGS

POSE = (-610.0, 2270.0, -0.7)


def _integrated(speed: float, accel: float, decel: float, jerk: float, t: np.ndarray) -> tuple:
    """U' = a, a' = -+jerk towards -decel, integrated numerically (to a stop)."""

    def rhs(_t: float, y: np.ndarray) -> list[float]:
        u, a = y
        if u <= 0.0:
            return [0.0, 0.0]
        gap = -decel - a
        return [a, np.clip(gap * 1e3, -jerk, jerk)]

    sol = solve_ivp(rhs, (0.0, t[-1]), [speed, accel], t_eval=t, max_step=1e-3, rtol=1e-9)
    return np.maximum(sol.y[0], 0.0), -sol.y[1]


@pytest.mark.parametrize(("speed", "accel"), [(20.0, 0.0), (15.0, 2.0), (25.0, -4.5)])
def test_braking_speeds_follow_the_jerk_limited_ramp(speed: float, accel: float) -> None:
    t = np.linspace(0.0, 8.0, 81)
    decels = np.array([4.75, 2.0])
    u, d = braking_speeds(speed, t, decels, 5.0, accel)
    for k, decel in enumerate(decels):
        u_ref, d_ref = _integrated(speed, accel, decel, 5.0, t)
        moving = u_ref > 0.05
        assert u[k] == pytest.approx(u_ref, abs=0.02)
        assert d[k][moving] == pytest.approx(d_ref[moving], abs=0.02)
    assert np.all(np.diff(u[0]) <= 1e-12) or accel > 0.0


@pytest.mark.parametrize("decel", [0.0, 2.0, 4.75, -1.5])
def test_lift_off_limit_while_braking_leaves_the_rear_tyre_at_the_threshold(decel: float) -> None:
    # Eq. 17-23 from agv_core.vehicle: U' - V r = a_x = -decel, V' + U r = a_y, V = r = 0.
    s, v = SETTINGS, VehicleParams()
    a_y = s.a_y_limit(decel)
    loads = tire_loads(-decel, 0.0, 0.0, a_y, 20.0, v)
    assert min(loads.F_zrl, loads.F_zrr) == pytest.approx(v.F_z_threshold, abs=1e-6)
    assert s.a_y_limit(decel) < s.a_y_max or decel <= 0.0


def test_a_turn_that_curls_up_inside_leaves_the_opening_reachable() -> None:
    # A spiral: its polar angle grows to 30 deg and falls back (it curls up near the sensor).
    theta = np.deg2rad(np.concatenate((np.linspace(0, 30, 40), np.linspace(29.5, 10, 20))))[None, :]
    keep = bounding(theta, np.ones_like(theta, dtype=bool))
    assert keep[0, :40].all() and not keep[0, 40:].any()
    span = (np.deg2rad(40.0), np.deg2rad(60.0))
    inside = np.ones_like(keep)
    assert turns_reach(theta, keep, inside, span)  # never left, never arrived: no bound
    inside[0, 30:] = False  # leaves the sub-regions at 22 deg, before the span
    assert not turns_reach(theta, keep, inside, span)
    inside = np.ones_like(keep)
    inside[0, 45:] = False  # leaves them only after it stopped bounding
    assert turns_reach(theta, keep, inside, span)
    assert turns_reach(theta, keep, inside, (np.deg2rad(20.0), np.deg2rad(60.0)))


def _wall_ahead(distance: float) -> list:
    """A wall ``distance`` m ahead spanning +-35 deg: the openings start 35 deg off the heading."""
    wall = box((distance + 1.0, 0.0), 2.0, 2.0 * distance * np.tan(np.deg2rad(35.0)))
    return to_world([wall], POSE)


def test_an_opening_round_a_wall_is_reachable_when_braking_has_begun() -> None:
    # 48 m ahead at 20 m/s: coasting, braking still has to build up at 5 m/s^3 and, braking
    # hard, the unloaded rear axle allows 3.2 instead of 4.9 m/s^2 sideways: the truck meets the
    # wall's margin before it has turned 35 deg. Already braking, or at 10 m/s, it gets round.
    s = scan(POSE, _wall_ahead(48.0))
    assert process(s, SETTINGS, speed=20.0, accel=0.0).sequences == ()
    assert process(s, SETTINGS, speed=20.0, accel=2.0).sequences == ()
    assert len(process(s, SETTINGS, speed=20.0, accel=-4.5).sequences) == 2
    assert len(process(s, SETTINGS, speed=10.0, accel=0.0).sequences) == 2


def test_non_finite_acceleration_is_refused() -> None:
    with pytest.raises(ValueError, match="accel"):
        process(scan(POSE, []), SETTINGS, accel=float("nan"))
