"""Standard manoeuvres on the 14-DoF plant, as in the paper's Figs. 7-12.

Each returns a ``Record`` of time series; ``bench/vehicle_validation.py`` turns them into the
numbers the paper reports, and the tests use them to check the plant.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from agv_core.plant.driver import Driver
from agv_core.plant.model import IDX, N_STATE
from agv_core.plant.plant import Plant, PlantInputs, PlantState


@dataclass(frozen=True)
class Record:
    """Time series of one run, one row per control period."""

    t: np.ndarray
    u: np.ndarray
    v: np.ndarray
    r: np.ndarray
    a_x: np.ndarray
    a_y: np.ndarray
    F_z: np.ndarray  # (n, 4) tire loads, order fl, fr, rl, rr
    F_z_min: np.ndarray  # (n, 4) smallest loads within each period
    delta: np.ndarray
    roll: np.ndarray
    x: np.ndarray  # (n, N_STATE) full plant states

    @property
    def lifted_off(self) -> bool:
        return bool(np.min(self.F_z_min) <= 0.0)


Policy = Callable[[PlantState], PlantInputs]


def run(
    plant: Plant, policy: Policy, duration: float, stop: Callable[[PlantState], bool] | None = None
) -> Record:
    """Step ``plant`` for ``duration`` seconds with inputs from ``policy`` (or until ``stop``)."""
    rows: list[PlantState] = []
    state = plant.state
    for _ in range(round(duration / plant.params.control_period)):
        state = plant.step(policy(state))
        rows.append(state)
        if stop is not None and stop(state):
            break
    x = np.array([s.x for s in rows]).reshape(len(rows), N_STATE)

    def column(name: str) -> np.ndarray:
        return x[:, IDX[name]].copy()

    return Record(
        t=np.array([s.t for s in rows]),
        u=column("u"),
        v=column("v"),
        r=column("r"),
        a_x=np.array([s.a_x for s in rows]),
        a_y=np.array([s.a_y for s in rows]),
        F_z=np.array([s.F_z for s in rows]),
        F_z_min=np.array([s.F_z_min for s in rows]),
        delta=column("delta"),
        roll=column("phi"),
        x=x,
    )


def full_throttle(plant: Plant, duration: float = 80.0) -> Record:
    """Full throttle from rest, straight ahead (first half of paper Fig. 11)."""
    plant.reset(0.0, 0.0, 0.0, 0.0)
    return run(plant, lambda _s: PlantInputs(throttle=1.0), duration)


def full_brake(plant: Plant, speed: float) -> Record:
    """Full brake from ``speed`` down to a crawl (second half of paper Fig. 11)."""
    plant.reset(0.0, 0.0, 0.0, speed)
    return run(plant, lambda _s: PlantInputs(brake=1.0), 60.0, stop=lambda s: s.u < 1.0)


def constant_pedal(
    plant: Plant, throttle: float, brake: float, speed: float, duration: float
) -> Record:
    """One run of paper Fig. 7's simulation sets: a constant pedal, zero steering."""
    plant.reset(0.0, 0.0, 0.0, speed)
    return run(
        plant,
        lambda _s: PlantInputs(throttle=throttle, brake=brake),
        duration,
        stop=lambda s: s.u < 1.0,
    )


def sine_steer(
    plant: Plant,
    duration: float = 100.0,
    steer_amplitude_deg: float = 1.5,
    steer_period: float = 6.0,
    speed_range: tuple[float, float] = (8.0, 26.0),
    speed_period: float = 50.0,
) -> Record:
    """Paper Fig. 9: sinusoidal steering while the speed varies at a slower frequency."""
    low, high = speed_range
    plant.reset(0.0, 0.0, 0.0, low)
    driver = Driver(plant.params.vehicle)
    dt = plant.params.control_period
    amplitude = math.radians(steer_amplitude_deg)

    def policy(state: PlantState) -> PlantInputs:
        t = state.t
        U_ref = low + (high - low) * 0.5 * (1.0 - math.cos(2.0 * math.pi * t / speed_period))
        delta = amplitude * math.sin(2.0 * math.pi * t / steer_period)
        return driver.cruise(U_ref, delta, state, dt)

    return run(plant, policy, duration)
