"""Settings of the LIDAR data processor (paper section 2), with the truck numbers it needs.

The truck's numbers are fields without defaults: this package neither depends on
``agv_core.vehicle`` nor keeps a copy of them. ``agv_core.sim.truck.vehicle_region_settings``
fills them in from a ``VehicleParams``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agv_core.checks import require_finite, require_non_negative, require_positive

MAX_MARGIN_BUFFER = 10.0  # m
MAX_SIMPLIFY_TOL = 5.0  # m

__all__ = ["RegionSettings"]


@dataclass(frozen=True)
class RegionSettings:
    """Line simplification, safety margin, partition and sequence settings.

    Truck (required, no defaults; docs/vehicle.md, "Parameters"): ``truck_width``,
    ``truck_length`` (m; the length is not used here), ``wheelbase`` L and steering limit
    ``delta_max_deg``; the static rear axle load ``F_zr0``, the tyre lift-off threshold
    ``F_z_threshold`` (N) and the rear lateral and longitudinal load transfer coefficients
    ``K_zyr``, ``K_zx`` (N per m/s^2) give the lift-off lateral acceleration (lower when
    braking); ``brake_decel`` (m/s^2, the largest deceleration of the planner's envelope, Eq. 9)
    and ``brake_jerk`` (m/s^3, Eq. 10) bound the braking turns of the reach test.

    Processor: ``margin_buffer`` (m) is added to half the width: margin = 1.1 + 0.5 = 1.6 m for
    the default truck; the planner treats the truck as a point, so sub-regions keep this far
    from the scanned obstacles and their shadow edges; the buffer absorbs tracking error.
    ``simplify_tol`` (m) is the Douglas-Peucker tolerance (added to the erosion distance).
    A jump between returns over max(``jump_threshold``, ``jump_factor`` r sin(eps)) starts a new
    obstacle; within an obstacle, returns more than ``steep_factor`` ray spacings apart are
    joined by a staircase (see ``simplify``). Range chords lie on a ``max_chord_deg`` grid;
    ``mitre_limit`` bounds the mitred corners of the margin; ``merge_loss`` is the area
    fraction a merge of thin pieces may lose.
    Openings narrower than ``min_opening_width`` (m) at their far side are not sequence targets;
    at most ``max_sequences`` sequences are returned. An opening that none of ``brake_levels``
    braking turns reaches through the sub-regions leading to it, leaving them by at most
    ``reach_tol`` (m), is infeasible too (``feasibility``; ``reach_test`` False leaves only the
    turning-circle test). The levels run from no braking to ``brake_decel``, built up at
    ``brake_jerk``.
    """

    truck_width: float
    truck_length: float
    wheelbase: float
    delta_max_deg: float
    F_zr0: float
    F_z_threshold: float
    K_zyr: float
    K_zx: float
    brake_decel: float
    brake_jerk: float
    margin_buffer: float = 0.5
    simplify_tol: float = 0.15
    jump_threshold: float = 0.5
    jump_factor: float = 3.0
    steep_factor: float = 1.0
    max_chord_deg: float = 15.0
    mitre_limit: float = 2.0
    merge_loss: float = 0.1
    min_opening_width: float = 2.0
    max_sequences: int = 3
    reach_test: bool = True
    brake_levels: int = 4
    reach_tol: float = 0.3

    def __post_init__(self) -> None:
        require_finite(self)
        require_positive(self, "truck_width", "truck_length", "wheelbase", "K_zyr", "simplify_tol",
                         "brake_jerk")  # fmt: skip
        require_non_negative(self, "margin_buffer", "jump_threshold", "jump_factor",
                             "steep_factor", "brake_decel", "reach_tol", "K_zx")  # fmt: skip
        if not 0.0 < self.delta_max_deg < 90.0:
            raise ValueError("RegionSettings.delta_max_deg: must be in (0, 90)")
        # a wider buffer or a coarser tolerance erodes every drivable road to nothing
        if self.margin_buffer > MAX_MARGIN_BUFFER:
            raise ValueError(
                f"RegionSettings.margin_buffer: must be <= {MAX_MARGIN_BUFFER:g} m, "
                f"got {self.margin_buffer:g}"
            )
        if self.simplify_tol > MAX_SIMPLIFY_TOL:
            raise ValueError(
                f"RegionSettings.simplify_tol: must be <= {MAX_SIMPLIFY_TOL:g} m, "
                f"got {self.simplify_tol:g}"
            )
        if not 1.0 <= self.max_chord_deg <= 60.0:
            raise ValueError("RegionSettings.max_chord_deg: must be in [1, 60]")
        if not 0.0 <= self.merge_loss < 1.0:
            raise ValueError("RegionSettings.merge_loss: must be in [0, 1)")
        if self.mitre_limit < 1.0:
            raise ValueError("RegionSettings.mitre_limit: must be >= 1")
        if self.a_y_max <= 0.0:
            raise ValueError("RegionSettings: F_zr0/2 must exceed F_z_threshold")
        if int(self.max_sequences) != self.max_sequences or self.max_sequences < 0:
            raise ValueError("RegionSettings.max_sequences: must be a non-negative integer")
        if int(self.brake_levels) != self.brake_levels or self.brake_levels < 1:
            raise ValueError("RegionSettings.brake_levels: must be an integer >= 1")
        if self.a_y_limit(self.brake_decel) <= 0.0:
            raise ValueError("RegionSettings.brake_decel: leaves no lateral acceleration before "
                             "a rear tyre lifts off")  # fmt: skip

    @property
    def margin(self) -> float:
        """Safety margin (m): half the truck's width plus the buffer."""
        return 0.5 * self.truck_width + self.margin_buffer

    @property
    def a_y_max(self) -> float:
        """Lateral acceleration (m/s^2) at which a rear tyre lifts off: (F_zr0/2 - F_z,th)/K_zyr.

        From the rear tyre load F_zr0/2 - K_zyr a_y >= F_z,threshold (paper Eq. 23 at a_x = 0).
        """
        return self.a_y_limit(0.0)

    def a_y_limit(self, decel: float | np.ndarray) -> float | np.ndarray:
        """Lift-off lateral acceleration (m/s^2) while braking at ``decel`` (m/s^2, < 0 for
        accelerating): (F_zr0/2 - K_zx decel/2 - F_z,th)/K_zyr (paper Eq. 23 with a_x = -decel)."""
        return (0.5 * self.F_zr0 - 0.5 * self.K_zx * decel - self.F_z_threshold) / self.K_zyr

    def turning_radius(self, speed: float) -> float:
        """Smallest turning radius (m) at ``speed``: max(L/tan(delta_max), U^2/a_y,max)."""
        if not np.isfinite(speed) or speed < 0.0:
            raise ValueError(f"speed: must be a finite number >= 0, got {speed}")
        return float(self.turning_radii(np.array([speed]))[0])

    def turning_radii(self, speeds: np.ndarray, decels: np.ndarray | float = 0.0) -> np.ndarray:
        """Smallest turning radii at ``speeds`` while braking at ``decels`` (not checked)."""
        geometric = self.wheelbase / np.tan(np.deg2rad(self.delta_max_deg))
        a_y = np.maximum(self.a_y_limit(np.asarray(decels)), 1e-6)
        return np.maximum(geometric, np.asarray(speeds) ** 2 / a_y)
