"""Parameters of the 14-DoF plant truck (docs/vehicle.md, "The 14-DoF plant").

HMMWV-like: mass, yaw inertia and axle positions are the planning model's; the suspension,
tires, powertrain and brake were chosen so that the plant reproduces the paper's figures
(top speed 30.4 m/s, Fig. 11; acceleration envelope, Fig. 12; load transfer, Figs. 7-9).
``bench/vehicle_validation.py`` measures how well it does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from agv_core.checks import require_finite, require_positive
from agv_core.vehicle.params import VehicleParams


@dataclass(frozen=True)
class SuspensionParams:
    """Per-corner springs and dampers, linear about static equilibrium; roll axes at the ground.

    ``body_stop`` [rad] is the roll or pitch angle past which the truck counts as overturned.
    """

    m_u: float = 75.0
    h_s: float = 1.05
    I_xx: float = 1079.0
    I_yy: float = 2956.0
    k_f: float = 39000.0
    k_r: float = 62000.0
    c_f: float = 4500.0
    c_r: float = 5500.0
    k_t: float = 2.1e6
    c_t: float = 500.0
    body_stop: float = math.radians(35.0)
    k_body_stop: float = 1.0e6
    c_body_stop: float = 1.0e5

    def __post_init__(self) -> None:
        require_finite(self)
        require_positive(
            self, "m_u", "h_s", "I_xx", "I_yy", "k_f", "k_r", "c_f", "c_r", "k_t", "body_stop"
        )
        if self.c_t < 0:
            raise ValueError(f"SuspensionParams.c_t must be >= 0, got {self.c_t!r}")


@dataclass(frozen=True)
class CombinedSlipTire:
    """Longitudinal magic formula and the combined-slip weighting functions G_xa, G_yk."""

    radius: float = 0.47
    I_wheel: float = 6.0
    mu_x: float = 0.85
    C_x: float = 1.65
    E_x: float = 0.0
    k_x: float = 12.0
    r_Bx1: float = 12.35
    r_Bx2: float = 10.77
    r_Cx1: float = 1.092
    r_By1: float = 6.461
    r_By2: float = 4.196
    r_Cy1: float = 1.081
    rolling_resistance: float = 0.015
    u_eps: float = 2.0

    def __post_init__(self) -> None:
        require_finite(self)
        require_positive(self, "radius", "I_wheel", "mu_x", "C_x", "k_x", "u_eps")


@dataclass(frozen=True)
class PowertrainParams:
    """Engine map, torque converter, automatic gearbox with its shift schedule, differential.

    The defaults were fitted (``scripts/tune_powertrain.py``) so that full throttle and full
    brake reproduce the paper's Fig. 11 (top speed 30.4 m/s) and Fig. 12 (the envelope of
    Eq. 24-25): the paper's truck accelerates less than Chrono's HMMWV engine data (793 N m
    peak) would make it, so the full-load curve here is flatter and lower (430 N m), with a
    governor cutting it to zero at 3400 rpm. ``rho_CdA`` is air density times drag area.

    Engine torque maps are (rpm, N m) breakpoints; the torque converter's capacity factor K (in
    rad/s per sqrt(N m)) and torque ratio are (speed ratio, value) breakpoints. Drive torque
    is split equally over the four wheels (open differentials).
    """

    engine_rpm: tuple[float, ...] = (0.0, 1000.0, 3000.0, 3200.0, 3400.0)
    engine_torque: tuple[float, ...] = (322.0, 430.0, 387.0, 258.0, 0.0)
    engine_drag: tuple[float, float] = (25.0, 0.12)
    idle_rpm: float = 700.0
    idle_gain: float = 8.0
    J_engine: float = 0.6
    tc_speed_ratio: tuple[float, ...] = (0.0, 0.64, 0.9, 0.97, 1.0)
    tc_capacity: tuple[float, ...] = (13.1, 13.1, 17.0, 32.8, 65.5)
    tc_torque_ratio: tuple[float, ...] = (1.52, 1.0, 1.0, 1.0, 1.0)
    gear_ratios: tuple[float, ...] = (1.235, 1.0)
    final_drive: float = 4.88
    upshift_speeds: tuple[float, ...] = (10.2,)
    downshift_hysteresis: float = 2.0
    efficiency: float = 0.93
    rho_CdA: float = 3.23

    def __post_init__(self) -> None:
        require_finite(self)
        require_positive(self, "idle_rpm", "J_engine", "final_drive", "efficiency", "rho_CdA")
        for xs, ys in (
            ("engine_rpm", "engine_torque"),
            ("tc_speed_ratio", "tc_capacity"),
            ("tc_speed_ratio", "tc_torque_ratio"),
        ):
            if len(getattr(self, xs)) != len(getattr(self, ys)):
                raise ValueError(f"PowertrainParams.{xs} and {ys} must have the same length")
            if any(b <= a for a, b in zip(getattr(self, xs), getattr(self, xs)[1:], strict=False)):
                raise ValueError(f"PowertrainParams.{xs} must be strictly increasing")
        if len(self.upshift_speeds) != len(self.gear_ratios) - 1:
            raise ValueError("PowertrainParams.upshift_speeds needs one speed per upshift")
        if any(g <= 0 for g in self.gear_ratios):
            raise ValueError(f"PowertrainParams.gear_ratios must be > 0, got {self.gear_ratios}")


@dataclass(frozen=True)
class ActuatorParams:
    """Single-state hydraulic brake and the steering actuator."""

    brake_torque_max_front: float = 1550.0
    brake_torque_max_rear: float = 1050.0
    tau_brake: float = 0.15
    tau_steer: float = 0.05
    steer_rate_max_deg: float = 30.0
    steer_max_deg: float = 30.0

    def __post_init__(self) -> None:
        require_finite(self)
        require_positive(self, "tau_brake", "tau_steer", "steer_rate_max_deg", "steer_max_deg")

    @property
    def steer_max(self) -> float:
        return math.radians(self.steer_max_deg)

    @property
    def steer_rate_max(self) -> float:
        return math.radians(self.steer_rate_max_deg)


@dataclass(frozen=True)
class PlantParams:
    """Everything the 14-DoF plant needs; ``vehicle`` holds mass, inertia, axles and the tire."""

    vehicle: VehicleParams = field(default_factory=VehicleParams)
    suspension: SuspensionParams = field(default_factory=SuspensionParams)
    tire: CombinedSlipTire = field(default_factory=CombinedSlipTire)
    powertrain: PowertrainParams = field(default_factory=PowertrainParams)
    actuators: ActuatorParams = field(default_factory=ActuatorParams)
    dt: float = 0.001
    substeps: int = 20

    def __post_init__(self) -> None:
        require_finite(self)
        require_positive(self, "dt", "substeps")
        if 4 * self.suspension.m_u >= self.vehicle.M:
            raise ValueError("SuspensionParams.m_u: four unsprung masses exceed the total mass")

    @property
    def control_period(self) -> float:
        """Length of one call of the compiled integrator [s]; inputs are held over it."""
        return self.dt * self.substeps
