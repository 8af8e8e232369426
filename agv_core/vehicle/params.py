"""HMMWV-like parameters of the planning model (docs/vehicle.md, "Parameters").

Numbers the paper leaves out come from the authors' later open-source code for the same vehicle.
Every dataclass is frozen and validates itself: build variants with ``dataclasses.replace``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from agv_core.checks import require_finite, require_ordered, require_positive

GRAVITY = 9.81
LOAD_SUM_TOL = 0.01  # share of M g by which the two static axle loads may miss it


@dataclass(frozen=True)
class PacejkaLateral:
    """Pure-slip magic-formula coefficients for the lateral force of one axle (nominal FZ0)."""

    FZ0: float = 35000.0
    PCY1: float = 1.5874
    PDY1: float = 0.73957
    PDY2: float = -0.075004
    PEY1: float = 0.37562
    PEY2: float = -0.069325
    PEY3: float = 0.29168
    PKY1: float = -10.289
    PKY2: float = 3.3343
    PHY1: float = 0.0056509
    PHY2: float = -0.0020257
    PVY1: float = 0.015216
    PVY2: float = -0.010365

    def __post_init__(self) -> None:
        require_finite(self)
        require_positive(self, "FZ0", "PCY1", "PDY1", "PKY2")
        if not self.PKY1 < 0:
            raise ValueError(
                f"PacejkaLateral.PKY1 must be < 0 (force opposes slip), got {self.PKY1}"
            )

    def scaled(self, share: float) -> PacejkaLateral:
        """The same tire curve for a ``share`` of the axle (0.5: one of its two tires)."""
        return replace(self, FZ0=self.FZ0 * share)


@dataclass(frozen=True)
class AccelEnvelope:
    """Speed-dependent acceleration limits, paper Eq. (24)-(25): cubic polynomials in U.

    ``c_max`` = (c1, c2, c3, c4) and ``c_min`` = (c5, c6, c7, c8), highest power first.
    """

    c_max: tuple[float, float, float, float] = (-1.28015e-4, 8.58619e-3, -0.225657, 3.08283)
    c_min: tuple[float, float, float, float] = (-1.38537e-4, 6.84703e-3, -0.120391, -3.55887)

    def __post_init__(self) -> None:
        require_finite(self)
        for name in ("c_max", "c_min"):
            if len(getattr(self, name)) != 4:
                raise ValueError(f"AccelEnvelope.{name} must have 4 coefficients")


@dataclass(frozen=True)
class VehicleParams:
    """The 3-DoF planning model's truck (paper Eq. 14-25) with the OCP's physical bounds.

    ``front_overhang`` is the body ahead of the front axle; with ``length`` and ``width`` it gives
    the footprint used for collisions. ``F_zf0`` and ``F_zr0`` are the authors' published static
    axle loads; they sum to M g but put the CG 1.2 cm ahead of L_f, L_r (docs/vehicle.md, "Where
    the model departs from the authors' code"); ``balanced_axle_loads`` are the ones L_f, L_r give.
    """

    M: float = 2688.7
    I_zz: float = 4110.1
    L_f: float = 1.5775
    L_r: float = 1.7245
    K_zx: float = 806.0
    K_zyf: float = 675.0
    K_zyr: float = 1076.0
    width: float = 2.2
    length: float = 4.6
    front_overhang: float = 0.9
    track: float = 1.82
    g: float = GRAVITY
    delta_max_deg: float = 30.0
    s_max_deg: float = 5.0
    J_max: float = 5.0
    U_min: float = 0.01
    U_max: float = 29.0
    F_z_threshold: float = 1000.0
    F_zf0: float = 13680.0
    F_zr0: float = 12696.0
    tire: PacejkaLateral = field(default_factory=PacejkaLateral)
    envelope: AccelEnvelope = field(default_factory=AccelEnvelope)

    def __post_init__(self) -> None:
        require_finite(self)
        require_positive(
            self,
            "M",
            "I_zz",
            "L_f",
            "L_r",
            "width",
            "length",
            "track",
            "g",
            "delta_max_deg",
            "s_max_deg",
            "J_max",
            "U_max",
            "F_zf0",
            "F_zr0",
        )
        weight = self.M * self.g
        if abs(self.F_zf0 + self.F_zr0 - weight) > LOAD_SUM_TOL * weight:
            raise ValueError(
                f"VehicleParams: F_zf0 + F_zr0 ({self.F_zf0 + self.F_zr0:g} N) must equal M g "
                f"({weight:g} N) within {LOAD_SUM_TOL:.0%}"
            )
        for name in ("K_zx", "K_zyf", "K_zyr", "U_min", "F_z_threshold"):
            if getattr(self, name) < 0:
                raise ValueError(f"VehicleParams.{name} must be >= 0, got {getattr(self, name)!r}")
        require_ordered(self, "U_min", "U_max")
        if self.front_overhang + self.wheelbase >= self.length:
            raise ValueError(
                f"VehicleParams.length ({self.length}) must exceed wheelbase + front_overhang"
            )

    @property
    def wheelbase(self) -> float:
        return self.L_f + self.L_r

    def balanced_axle_loads(self) -> tuple[float, float]:
        """Axle loads at rest that balance the moments about the CG: M g L_r / L, M g L_f / L.

        The 14-DoF plant stands on these; the planning model uses ``F_zf0``, ``F_zr0`` in the
        static terms of paper Eq. (15)-(18).
        """
        weight = self.M * self.g
        return weight * self.L_r / self.wheelbase, weight * self.L_f / self.wheelbase

    @property
    def delta_max(self) -> float:
        return math.radians(self.delta_max_deg)

    @property
    def s_max(self) -> float:
        return math.radians(self.s_max_deg)

    @property
    def a_y_max(self) -> float:
        """Steady lateral acceleration at which a rear tire load reaches the threshold (Eq. 23)."""
        return (self.F_zr0 / 2.0 - self.F_z_threshold) / self.K_zyr

    def turning_radius(self, U: float) -> float:
        """Smallest turning radius at speed U: steering limit or rear lift-off, whichever binds."""
        return max(self.wheelbase / math.tan(self.delta_max), U * U / self.a_y_max)
