"""The 14-DoF plant against physics and the paper's figures."""

import math
from dataclasses import replace

import numpy as np
import pytest

from agv_core.plant import experiments as ex
from agv_core.plant.driver import Driver, constant_reference
from agv_core.plant.model import IDX
from agv_core.plant.params import PlantParams, SuspensionParams
from agv_core.plant.plant import Plant, PlantInputs
from agv_core.plant.validation import lateral_transfer, longitudinal_transfer
from agv_core.vehicle.envelope import a_x_max, a_x_min

G = 9.81


@pytest.fixture(scope="module")
def plant() -> Plant:
    return Plant()


def test_truck_at_rest_carries_its_weight_with_the_static_split(plant):
    plant.reset(10.0, -5.0, 0.7, 0.0)
    state = plant.run(PlantInputs(brake=1.0), 3.0)
    v = plant.params.vehicle
    assert sum(state.F_z) == pytest.approx(v.M * G, rel=1e-3)
    front, rear = state.F_z[0] + state.F_z[1], state.F_z[2] + state.F_z[3]
    assert front / rear == pytest.approx(v.L_r / v.L_f, rel=1e-3)
    # The smooth brake model lets the idling truck creep at about a centimetre a second.
    assert state.u < 0.02
    assert math.hypot(state.front_x - 10.0, state.front_y + 5.0) < 0.05


def test_straight_run_stays_straight(plant):
    plant.reset(0.0, 0.0, 0.0, 20.0)
    driver = Driver()
    rec = ex.run(plant, lambda s: driver.cruise(20.0, 0.0, s, 0.02), 20.0)
    assert np.max(np.abs(rec.x[:, IDX["Y"]])) < 1e-6
    assert np.max(np.abs(rec.r)) < 1e-9
    assert rec.x[-1, IDX["X"]] == pytest.approx(400.0, rel=0.01)


def test_steady_yaw_rate_gain_matches_the_linear_bicycle_model(plant):
    U, delta = 10.0, math.radians(1.0)
    plant.reset(0.0, 0.0, 0.0, U)
    driver = Driver()
    rec = ex.run(plant, lambda s: driver.cruise(U, delta, s, 0.02), 15.0)
    v = plant.params.vehicle
    stiffness = [
        -v.tire.PKY1 * v.tire.FZ0 * math.sin(2 * math.atan(F / (v.tire.PKY2 * v.tire.FZ0)))
        for F in v.balanced_axle_loads()  # the plant stands on these
    ]
    L = v.L_f + v.L_r
    K_us = v.M / L * (v.L_r / stiffness[0] - v.L_f / stiffness[1])
    gain = rec.u[-1] / (L + K_us * rec.u[-1] ** 2)
    assert rec.r[-1] / delta == pytest.approx(gain, rel=0.05)
    # Steady turning: the lateral acceleration is speed times yaw rate.
    assert rec.a_y[-1] == pytest.approx(rec.u[-1] * rec.r[-1], rel=0.01)


def _mechanical_energy(plant: Plant, x: np.ndarray) -> float:
    p = plant.params
    wheels = x[IDX["omega_fl"] : IDX["omega_rr"] + 1]
    return (
        0.5 * p.vehicle.M * (x[IDX["u"]] ** 2 + x[IDX["v"]] ** 2)
        + 0.5 * p.vehicle.I_zz * x[IDX["r"]] ** 2
        + 0.5 * p.tire.I_wheel * float(np.sum(wheels**2))
        + 0.5 * p.powertrain.J_engine * x[IDX["omega_e"]] ** 2
    )


def test_coasting_through_hard_steering_never_gains_energy(plant):
    plant.reset(0.0, 0.0, 0.0, 25.0)
    rec = ex.run(plant, lambda s: PlantInputs(steer=math.radians(10) * math.sin(1.5 * s.t)), 30.0)
    energy = np.array([_mechanical_energy(plant, x) for x in rec.x])
    assert np.all(np.diff(energy) <= 1e-3 * energy[0])
    assert energy[-1] < energy[0]


def test_sixty_seconds_of_hard_steering_and_braking_stay_finite(plant):
    plant.reset(0.0, 0.0, 0.0, 25.0)
    driver = Driver()

    def policy(s):
        steer = math.radians(5) * math.sin(2 * math.pi * s.t / 3)
        if s.t % 10 < 3:
            return PlantInputs(steer=steer, brake=1.0)
        return driver.cruise(25.0, steer, s, 0.02)

    rec = ex.run(plant, policy, 60.0)
    assert np.all(np.isfinite(rec.x))
    # Locked wheels in a hard turn spin the truck (u may turn negative while it slides).
    assert np.max(np.hypot(rec.u, rec.v)) < 26.0
    assert np.max(np.abs(rec.roll)) < math.radians(20)
    assert np.all(rec.F_z >= 0.0)


def test_a_wheel_lifts_off_past_the_rollover_limit(plant):
    plant.reset(0.0, 0.0, 0.0, 25.0)
    driver = Driver()
    rec = ex.run(plant, lambda s: driver.cruise(25.0, math.radians(6), s, 0.02), 4.0)
    assert rec.lifted_off
    rear_left = rec.F_z_min[:, 2]
    assert rear_left.min() == 0.0
    assert np.all(np.isfinite(rec.x))
    # The lift-off limit of Eq. (23) with F_z,threshold = 0 in steady cornering.
    v = plant.params.vehicle
    assert rec.a_y[np.argmin(rear_left)] > 0.8 * (v.balanced_axle_loads()[1] / 2) / v.K_zyr


def test_rolling_over_is_reported_and_the_state_stays_bounded(plant):
    plant.reset(0.0, 0.0, 0.0, 25.0)
    driver = Driver()
    seen_overturned = []
    rec = ex.run(
        plant,
        lambda s: (
            seen_overturned.append(s.overturned) or driver.cruise(25.0, math.radians(12), s, 0.02)
        ),
        6.0,
    )
    assert rec.lifted_off and any(seen_overturned)
    assert np.all(np.isfinite(rec.x))
    assert np.max(np.abs(rec.roll)) < math.radians(60)


def test_gentle_slalom_keeps_rear_loads_well_above_zero(plant):
    plant.reset(0.0, 0.0, 0.0, 20.0)
    driver = Driver()
    rec = ex.run(
        plant, lambda s: driver.cruise(20.0, math.radians(1.0) * math.sin(s.t), s, 0.02), 20.0
    )
    assert not rec.lifted_off
    assert rec.F_z[:, 2:].min() > 3000.0


@pytest.mark.parametrize("U", [7.5, 15.0, 22.5])
def test_full_pedals_follow_the_papers_acceleration_envelope(plant, U):
    env = plant.params.vehicle.envelope
    up = ex.full_throttle(plant, duration=50.0)
    down = ex.full_brake(plant, speed=29.0)
    near_up, near_down = np.abs(up.u - U) < 0.5, (np.abs(down.u - U) < 0.5) & (down.t > 0.6)
    assert np.mean(up.a_x[near_up]) == pytest.approx(a_x_max(U, env), rel=0.2)
    assert np.mean(down.a_x[near_down]) == pytest.approx(a_x_min(U, env), rel=0.2)


def test_load_transfer_coefficients_are_the_papers(plant):
    v = plant.params.vehicle
    assert longitudinal_transfer(plant, v) == pytest.approx(806.0, rel=0.2)
    kzyf, kzyr, rel_rms, _ = lateral_transfer(plant, v)
    assert kzyf == pytest.approx(675.0, rel=0.2)
    assert kzyr == pytest.approx(1076.0, rel=0.2)
    assert rel_rms <= 0.10


def test_cruise_holds_speed_through_a_slalom(plant):
    plant.reset(0.0, 0.0, 0.0, 20.0)
    driver = Driver()
    rec = ex.run(
        plant, lambda s: driver.cruise(20.0, math.radians(2.0) * math.sin(0.8 * s.t), s, 0.02), 25.0
    )
    assert np.max(np.abs(rec.u - 20.0)) < 0.5


def test_the_powertrain_creeps_at_idle_with_no_pedal(plant):
    plant.reset(0.0, 0.0, 0.0, 0.0)
    rec = ex.run(plant, lambda _s: PlantInputs(), 10.0)
    assert rec.u[-1] > 0.3  # the torque converter drives the wheels at idle


@pytest.mark.parametrize("U0", [0.6, 3.0])
def test_a_reference_at_rest_brings_the_truck_to_rest_and_holds_it(plant, U0):
    plant.reset(0.0, 0.0, 0.0, U0)
    driver = Driver()
    rest = constant_reference(0.0, 1.0, 0.0, 0.01)  # a braking plan past its stop (U_min)
    rec = ex.run(plant, lambda s: driver.follow(rest, s.t, s, 0.02), 15.0)
    held = rec.t > 5.0
    assert np.all(np.abs(rec.u[held]) <= 0.01)  # the brake's tanh(omega / 0.5) lets 1 cm/s by
    moved = np.hypot(*(rec.x[held][-1, :2] - rec.x[held][0, :2]))
    assert moved < 0.15


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: PlantParams(suspension=SuspensionParams(m_u=-1.0)), "m_u"),
        (lambda: replace(PlantParams(), dt=float("nan")), "dt"),
        (lambda: SuspensionParams(k_f=float("inf")), "k_f"),
        (lambda: PlantInputs(throttle=1.5), "throttle"),
        (lambda: PlantInputs(steer=float("nan")), "steer"),
    ],
)
def test_bad_values_are_refused_naming_the_field(make, field):
    with pytest.raises(ValueError, match=field):
        make()


def test_bad_reset_is_refused_and_changes_nothing(plant):
    plant.reset(1.0, 2.0, 0.0, 5.0)
    before = plant.state
    with pytest.raises(ValueError, match="speed"):
        plant.reset(0.0, 0.0, 0.0, float("nan"))
    assert plant.state is before
