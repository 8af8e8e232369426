"""The 14-DoF plant: integrates the CasADi model with fixed-step RK4 and shifts gears.

One call of the step function advances ``PlantParams.control_period`` (20 ms by default: twenty
1 ms RK4 steps); Python only runs between calls, for the shift schedule and bookkeeping. The call
reads and writes preallocated arrays in place (``InPlaceCall``, CasADi's ``Function.buffer``):
the same evaluation as ``step(x, u, n_total)``, without converting its inputs and outputs. With
``codegen = "on"`` the step function is generated C, compiled once into the per-user cache
(``agv_core.codegen``) and loaded on later runs; it computes the same numbers as the
interpreted one, bit for bit. "background" loads a library already in the cache and never
compiles (the web app, which must start at once).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from agv_core.codegen import Codegen, Libraries
from agv_core.plant.model import (
    IDX,
    INPUT_NAMES,
    N_STATE,
    OUT,
    RPM,
    STATE_NAMES,
    folded_step_function,
    geometry,
    step_function,
)
from agv_core.plant.params import PlantParams

WHEELS = ("fl", "fr", "rl", "rr")


@dataclass(frozen=True)
class PlantInputs:
    """Commands to the plant: road-wheel steering angle [rad], throttle and brake in [0, 1]."""

    steer: float = 0.0
    throttle: float = 0.0
    brake: float = 0.0

    def __post_init__(self) -> None:
        for name in ("steer", "throttle", "brake"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ValueError(f"PlantInputs.{name} must be finite, got {value!r}")
        for name in ("throttle", "brake"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(
                    f"PlantInputs.{name} must be in [0, 1], got {getattr(self, name)!r}"
                )


@dataclass(frozen=True)
class PlantState:
    """A snapshot of the plant after a step (safe to hand to other threads). Each state of
    ``model.STATE_NAMES`` reads as a float attribute: ``state.u``, ``state.psi``, ..."""

    t: float
    x: np.ndarray  # the full state vector, read-only, order of model.STATE_NAMES
    F_z: tuple[float, float, float, float]  # tire loads now [N]
    F_z_min: tuple[float, float, float, float]  # smallest tire loads during the last step [N]
    a_x: float
    a_y: float
    gear: int
    engine_torque: float
    front_offset: float  # CG to front axle [m]

    @property
    def front_x(self) -> float:
        """x of the front axle centre, the planning point (paper Fig. 5)."""
        return self.X + self.front_offset * math.cos(self.psi)

    @property
    def front_y(self) -> float:
        return self.Y + self.front_offset * math.sin(self.psi)

    @property
    def V_front(self) -> float:
        """Lateral speed of the CG as the planning model defines V (body frame)."""
        return self.v

    @property
    def engine_rpm(self) -> float:
        return self.omega_e / RPM

    overturn_angle: float = math.inf

    @property
    def overturned(self) -> bool:
        """True once roll or pitch passed the body stop: the truck has rolled over."""
        return max(abs(self.phi), abs(self.theta)) >= self.overturn_angle

    @property
    def lifted_off(self) -> bool:
        """True when a tire lost ground contact (load exactly 0) during the last step."""
        return min(self.F_z_min) <= 0.0


def _state_component(name: str) -> property:
    index = IDX[name]
    return property(lambda self: self.x.item(index), doc=f"``{name}`` of the state vector.")


for _name in STATE_NAMES:  # state.u, state.psi, ...: one property per state, as a float
    setattr(PlantState, _name, _state_component(_name))


class InPlaceCall:
    """``function`` evaluated on caller-owned arrays: each call reads ``inputs`` and overwrites
    ``outputs`` (CasADi's ``Function.buffer``: no conversion, no allocation). It runs the
    evaluation a plain call runs, so it gives the same numbers bit for bit."""

    def __init__(
        self, function: ca.Function, inputs: Sequence[np.ndarray], outputs: Sequence[np.ndarray]
    ) -> None:
        self.arrays = (*inputs, *outputs)  # the buffer points into them: keep them alive
        self._buffer, self._evaluate = function.buffer()
        for i, array in enumerate(inputs):
            self._buffer.set_arg(i, memoryview(array))
        for i, array in enumerate(outputs):
            self._buffer.set_res(i, memoryview(array))
        self.name = function.name()

    def __call__(self) -> None:
        self._evaluate()
        if self._buffer.ret() != 0:
            raise RuntimeError(f"{self.name}: evaluation failed (code {self._buffer.ret()})")


class Plant:
    """The 14-DoF truck. ``step`` advances one control period with inputs held."""

    def __init__(
        self,
        params: PlantParams | None = None,
        codegen: Codegen = "off",
        libraries: Libraries | None = None,
    ) -> None:
        self.params = params or PlantParams()
        self.compiled = False
        if codegen != "off":
            folded = folded_step_function(self.params)
            self._step, self.compiled = compiled(folded, codegen, libraries or Libraries())
        if not self.compiled:
            self._step = step_function(self.params)
        self._geometry = geometry(self.params)
        self._x = np.zeros(N_STATE)  # the state; the step reads it in place, so never rebound
        self._u = np.zeros(len(INPUT_NAMES))
        self._n = np.zeros(1)
        self._x_next = np.zeros(N_STATE)
        self._fz_min = np.zeros(4)
        self._outputs = np.zeros(len(OUT))
        self._call = InPlaceCall(
            self._step, (self._x, self._u, self._n), (self._x_next, self._fz_min, self._outputs)
        )
        self.reset(0.0, 0.0, 0.0, 0.0)

    def reset(self, front_x: float, front_y: float, psi: float, speed: float) -> PlantState:
        """Place the truck at rest on its springs with its front axle centre at (x, y)."""
        for name, value in (
            ("front_x", front_x),
            ("front_y", front_y),
            ("psi", psi),
            ("speed", speed),
        ):
            if not math.isfinite(value):
                raise ValueError(f"Plant.reset: {name} must be finite, got {value!r}")
        if speed < 0:
            raise ValueError(f"Plant.reset: speed must be >= 0, got {speed!r}")
        p = self.params
        x = self._x
        x[:] = 0.0
        x[IDX["X"]] = front_x - p.vehicle.L_f * math.cos(psi)
        x[IDX["Y"]] = front_y - p.vehicle.L_f * math.sin(psi)
        x[IDX["psi"]] = psi
        x[IDX["u"]] = speed
        for w in WHEELS:
            x[IDX[f"omega_{w}"]] = speed / p.tire.radius
        self._gear = self._gear_for(speed, 0)
        wheel = speed / p.tire.radius
        x[IDX["omega_e"]] = max(p.powertrain.idle_rpm * RPM, self._n_total() * wheel / 0.95)
        self._t = 0.0
        outputs = [0.0] * len(OUT)
        outputs[:4] = self._geometry.F_z0.tolist()
        self._state = self._snapshot(x.copy(), outputs[:4], outputs)
        return self._state

    @property
    def state(self) -> PlantState:
        return self._state

    def step(self, inputs: PlantInputs) -> PlantState:
        """Advance one control period (``params.control_period`` seconds)."""
        u = self._u
        u[0], u[1], u[2] = inputs.steer, inputs.throttle, inputs.brake
        self._n[0] = self._n_total()
        self._call()
        x = self._x_next.copy()
        self._x[:] = x
        components = x.tolist()
        if not all(map(math.isfinite, components)):
            raise FloatingPointError(f"plant state is no longer finite at t = {self._t:.3f} s")
        self._t += self.params.control_period
        self._gear = self._gear_for(components[IDX["u"]], self._gear)
        self._state = self._snapshot(x, self._fz_min.tolist(), self._outputs.tolist())
        return self._state

    def run(self, inputs: PlantInputs, duration: float) -> PlantState:
        """Hold ``inputs`` for ``duration`` seconds (rounded to whole control periods)."""
        for _ in range(round(duration / self.params.control_period)):
            self.step(inputs)
        return self._state

    def _n_total(self) -> float:
        pt = self.params.powertrain
        return pt.gear_ratios[self._gear] * pt.final_drive

    def _gear_for(self, speed: float, gear: int) -> int:
        """Shift schedule on road speed: up at ``upshift_speeds``, down with hysteresis."""
        pt = self.params.powertrain
        while gear < len(pt.gear_ratios) - 1 and speed > pt.upshift_speeds[gear]:
            gear += 1
        while gear > 0 and speed < pt.upshift_speeds[gear - 1] - pt.downshift_hysteresis:
            gear -= 1
        return gear

    def _snapshot(self, x: np.ndarray, fz_min: list, outputs: list) -> PlantState:
        """The state after a step from ``x`` (a copy the plant hands over) and the step's
        smallest loads and outputs as lists of floats."""
        x.flags.writeable = False
        return PlantState(
            t=self._t,
            x=x,
            F_z=tuple(outputs[:4]),
            F_z_min=tuple(fz_min),
            a_x=outputs[OUT["a_x"]],
            a_y=outputs[OUT["a_y"]],
            gear=self._gear,
            engine_torque=outputs[OUT["engine_torque"]],
            front_offset=self.params.vehicle.L_f,
            overturn_angle=self.params.suspension.body_stop,
        )


def compiled(function: ca.Function, codegen: Codegen, libraries: Libraries) -> tuple:
    """(the function loaded from its compiled library, True), or (``function``, False) when
    there is none ("background" never compiles; no compiler: one warning line). The plant's
    step compiles in seconds, so "on" compiles it right here."""
    path = libraries.path_of_function(function)
    if codegen == "on" and not libraries.ready(path) and libraries.available:
        libraries.compile_now([(path, [function])])
    if not libraries.ready(path):
        return function, False
    return ca.external(function.name(), str(path)), True
