"""Fields with room to stop (``stop_room``): the obstacle zone begins beyond the distance the
truck needs to brake to rest from its start speed, and every speed meets the same obstacles."""

from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from agv_core.sim.fields import FieldSpec, field_at_speeds, make_field
from agv_core.vehicle.envelope import a_x_min, stopping_distance
from agv_core.vehicle.params import AccelEnvelope, VehicleParams

ENVELOPE = VehicleParams().envelope


def braked_distance(U0: float, env: AccelEnvelope) -> float:
    """Distance to rest braking at a_x,min, integrated in time (an independent calculation)."""

    def rhs(_t, y):
        return [y[1], float(a_x_min(y[1], env)) if y[1] > 0 else 0.0]

    def stopped(_t, y):
        return y[1]

    stopped.terminal, stopped.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 60.0), [0.0, U0], events=stopped, rtol=1e-10, atol=1e-10)
    return float(sol.y_events[0][0][0])


def test_the_stopping_distance_of_a_constant_deceleration_is_u_squared_over_2a():
    flat = AccelEnvelope(c_max=(0.0, 0.0, 0.0, 3.0), c_min=(0.0, 0.0, 0.0, -4.0))
    assert stopping_distance(20.0, flat) == pytest.approx(20.0**2 / 8.0, rel=1e-9)
    assert stopping_distance(0.0, flat) == 0.0


@pytest.mark.parametrize("U0", [5.0, 15.0, 20.0, 29.0])
def test_the_stopping_distance_matches_braking_integrated_in_time(U0):
    assert stopping_distance(U0, ENVELOPE) == pytest.approx(braked_distance(U0, ENVELOPE), 1e-4)


@pytest.mark.parametrize("speed", [10.0, 20.0, 29.0])
def test_the_obstacle_zone_begins_beyond_the_stopping_distance(speed):
    spec = FieldSpec(index=1, density=20.0, start_speed=speed, stop_room=5.0)
    field = make_field(spec)
    start_free = max(spec.start_clear, braked_distance(speed, ENVELOPE) + 5.0)
    assert min(o.bounds[0] for o in field.world().obstacles) >= start_free - 1e-3
    goal_x = spec.corridor_length + start_free - spec.start_clear
    assert field.goal.x == pytest.approx(goal_x, abs=2e-3)
    assert field.start_blockers() == ()


def test_every_speed_meets_the_same_obstacles_shifted_along_x():
    spec = FieldSpec(index=4, density=10.0, start_speed=15.0, stop_room=5.0, moving_share=0.5)
    plain = make_field(replace(spec, stop_room=0.0))
    at = field_at_speeds(spec, (15.0, 25.0, 29.0))
    for speed, field in at.items():
        assert field == make_field(replace(spec, start_speed=speed))  # drawn alone: the same
        shift = field.goal.x - plain.goal.x
        for moved, original in zip(field.obstacles, plain.obstacles, strict=True):
            assert moved.velocity == original.velocity
            a = np.array(moved.polygon().exterior.coords)
            b = np.array(original.polygon().exterior.coords)
            assert np.allclose(a[:, 0], b[:, 0] + shift, atol=1.5e-3)
            assert np.array_equal(a[:, 1], b[:, 1])
    assert at[15.0].obstacles == plain.obstacles  # 15 m/s stops within the 50 m start_clear
