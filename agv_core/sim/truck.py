"""The LIDAR data processor's truck numbers, taken from the vehicle the planner plans for.

``RegionSettings`` has no defaults for them (``agv_core.regions`` does not import
``agv_core.vehicle``); this is the one place they come from.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from agv_core.regions.settings import RegionSettings
from agv_core.vehicle.envelope import a_x_min
from agv_core.vehicle.params import VehicleParams

BRAKE_SPEEDS = 200  # speeds 0..U_max at which the envelope's largest deceleration is sought


def truck_numbers(v: VehicleParams) -> dict[str, Any]:
    """The truck fields of ``RegionSettings`` for ``v``: its size, steering limit and rear axle
    loads (Eq. 17-18, 23); the braking turns of the reach test brake at most as hard as the
    envelope (Eq. 9) allows at any speed up to U_max, built up at the jerk limit (Eq. 10)."""
    speeds = np.linspace(0.0, v.U_max, BRAKE_SPEEDS)
    return {
        "truck_width": v.width,
        "truck_length": v.length,
        "wheelbase": v.wheelbase,
        "delta_max_deg": v.delta_max_deg,
        "F_zr0": v.F_zr0,
        "F_z_threshold": v.F_z_threshold,
        "K_zyr": v.K_zyr,
        "K_zx": v.K_zx,
        "brake_decel": float(np.max(-a_x_min(speeds, v.envelope))),
        "brake_jerk": v.J_max,
    }


def vehicle_region_settings(
    v: VehicleParams, base: RegionSettings | None = None, **overrides: Any
) -> RegionSettings:
    """The processor's settings for the truck ``v``: ``base``'s others (default: the
    ``RegionSettings`` defaults) with ``overrides``, and the truck numbers of ``v``."""
    truck = truck_numbers(v)
    if base is None:
        return RegionSettings(**truck, **overrides)
    return replace(base, **overrides, **truck)
