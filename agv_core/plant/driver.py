"""The low-level driver: turns a planned steering and speed profile into plant inputs.

Steering is fed forward (the plan's road-wheel angle). Speed is tracked with a PI loop on the
speed error around a feed-forward acceleration, mapped to throttle or brake through the
acceleration envelope of paper Eq. (24)-(25): full throttle gives about a_x,max(U), full brake
about a_x,min(U), no pedal the coasting deceleration. The constant-speed baseline uses the same
loop with a fixed speed and no feed-forward (``cruise``).

A reference that asks for rest (U below ``U_REST_REF``, no acceleration) is held with the full
brake once the truck is slower than ``U_HOLD``: the powertrain creeps at idle (the torque
converter drives the wheels with no throttle), so a PI loop alone would leave the truck crawling.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from agv_core.checks import require_finite, require_positive
from agv_core.plant.plant import PlantInputs, PlantState
from agv_core.vehicle.envelope import a_x_max, a_x_min
from agv_core.vehicle.params import VehicleParams

U_REST_REF = 0.1  # [m/s]: a reference speed this low means "stop here"
U_HOLD = 0.5  # [m/s]: below it a stop is finished with the full brake, and held


@dataclass(frozen=True)
class DriverGains:
    """PI gains of the speed loop [1/s, 1/s^2], integral clamp [m/s^2] and the driver's own
    estimate of rolling resistance and drag (air density times drag area) for coasting."""

    k_p: float = 1.2
    k_i: float = 0.4
    integral_limit: float = 1.5
    rolling: float = 0.015
    rho_CdA: float = 3.23

    def __post_init__(self) -> None:
        require_finite(self)
        require_positive(self, "k_p", "integral_limit")


@dataclass(frozen=True)
class Reference:
    """A planned profile in absolute time: road-wheel angle, speed and acceleration samples."""

    t: np.ndarray
    delta_f: np.ndarray
    U: np.ndarray
    a_x: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.t)
        for name in ("delta_f", "U", "a_x"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"Reference.{name} must have as many samples as t ({n})")
        for name in ("t", "delta_f", "U", "a_x"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"Reference.{name} must be finite")
        if n == 0 or np.any(np.diff(self.t) <= 0):
            raise ValueError("Reference.t must be non-empty and strictly increasing")

    def at(self, t: float) -> tuple[float, float, float]:
        """(delta_f, U, a_x) at time t, held constant beyond the ends."""
        return (
            float(np.interp(t, self.t, self.delta_f)),
            float(np.interp(t, self.t, self.U)),
            float(np.interp(t, self.t, self.a_x)),
        )


@dataclass
class Driver:
    """Speed and steering tracking with memory (the PI integral); one per plant."""

    vehicle: VehicleParams = field(default_factory=VehicleParams)
    gains: DriverGains = field(default_factory=DriverGains)
    _integral: float = 0.0

    def reset(self) -> None:
        self._integral = 0.0

    def follow(self, ref: Reference, t: float, state: PlantState, dt: float) -> PlantInputs:
        """Inputs that track ``ref`` at time ``t`` (``dt``: time until the next call)."""
        delta_f, U_ref, a_ref = ref.at(t)
        return self._inputs(delta_f, U_ref, a_ref, state, dt)

    def cruise(self, U_set: float, delta_f: float, state: PlantState, dt: float) -> PlantInputs:
        """Constant-speed mode of the baseline: hold ``U_set`` while steering ``delta_f``."""
        return self._inputs(delta_f, U_set, 0.0, state, dt)

    def _inputs(
        self, delta_f: float, U_ref: float, a_ff: float, state: PlantState, dt: float
    ) -> PlantInputs:
        if U_ref < U_REST_REF and a_ff <= 0.0 and state.u < U_HOLD:
            self._integral = 0.0
            return PlantInputs(steer=float(delta_f), throttle=0.0, brake=1.0)
        error = U_ref - state.u
        g = self.gains
        integral = self._integral + g.k_i * error * dt
        self._integral = min(max(integral, -g.integral_limit), g.integral_limit)
        a_cmd = a_ff + g.k_p * error + self._integral
        throttle, brake = self.pedals(a_cmd, state.u)
        return PlantInputs(steer=float(delta_f), throttle=throttle, brake=brake)

    def coasting(self, U: float) -> float:
        """Estimated deceleration with no pedal pressed [m/s^2] (rolling resistance and drag)."""
        g = self.gains
        return -(g.rolling * self.vehicle.g + 0.5 * g.rho_CdA * U * U / self.vehicle.M)

    def pedals(self, a_cmd: float, U: float) -> tuple[float, float]:
        """(throttle, brake) for a wanted acceleration at speed U, from the envelope."""
        env = self.vehicle.envelope
        U = max(U, 0.0)
        a_coast = self.coasting(U)
        if a_cmd >= a_coast:
            span = max(a_x_max(U, env) - a_coast, 1e-3)
            return float(min(1.0, (a_cmd - a_coast) / span)), 0.0
        span = min(a_x_min(U, env) - a_coast, -1e-3)
        return 0.0, float(min(1.0, (a_cmd - a_coast) / span))


def constant_reference(t0: float, duration: float, delta_f: float, U: float) -> Reference:
    """A reference holding one steering angle and speed (useful for tests and cruising)."""
    t = np.array([t0, t0 + max(duration, 1e-6)])
    return Reference(t, np.full(2, delta_f), np.full(2, U), np.zeros(2))


__all__ = ["Driver", "DriverGains", "Reference", "constant_reference"]
