"""Where the OCP aims and how it weighs the approach line (paper Eq. 26-27 and 30).

The truck is to pass through the target from phi_g (paper section 4), not to stop there, so
the OCP's goal p_g is an *aim point* one LIDAR range beyond the target: aimed at the target
itself, s_T/s_0 (Eq. 26) would make every plan near the end brake to end on it.

Away from the target the aim lies on the line from the truck through the target, so a truck
that an obstacle pushed off the approach line still heads through the target rather than
parallel to the line. That pull is weak: a plan that ends 50 m short of the aim 2 m to one
side is 0.04 m farther from it. A goal as wide as a lane needs more. On the *final approach*
(within R_lidar of the target, the truck's heading and its bearing to the target both within
``approach_cone_deg`` of phi_g) and with ``w_I2_approach`` > 0, the aim lies on the target's
approach line instead, so that I2 (Eq. 30, the squared offset from the line through p_g along
phi_g) measures the offset from the target's own line, and I2 is weighted at least
``w_I2_approach``: the plans close on the line before they reach the target.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from agv_core.planning.plan import Goal
from agv_core.planning.settings import PlannerSettings, Weights

__all__ = ["CORRIDOR_RANGE", "aim", "on_final_approach", "weights"]

CORRIDOR_RANGE = 40.0  # [m]: on the final approach this near the target, the closed loop also
# offers the corridor to it (``regions.turn_corridor``): the partition's fan of slivers round
# the sensor puts a move across the lane off to the far end of every plan


def on_final_approach(
    target: Goal, x: float, y: float, psi: float, settings: PlannerSettings
) -> bool:
    """Whether the front axle at (x, y) heading ``psi`` is on the target's final approach:
    ``w_I2_approach`` > 0, the target within R_lidar and ahead along phi_g, and both the
    heading and the bearing to the target within ``approach_cone_deg`` of phi_g."""
    if settings.w_I2_approach <= 0.0:
        return False
    dx, dy = target.x - x, target.y - y
    if math.hypot(dx, dy) >= settings.R_lidar:
        return False
    cone = math.cos(math.radians(settings.approach_cone_deg))
    bearing = math.atan2(dy, dx)
    return math.cos(bearing - target.phi_g) > cone and math.cos(psi - target.phi_g) > cone


def aim(target: Goal, x: float, y: float, psi: float, settings: PlannerSettings) -> Goal:
    """The goal the OCP aims at from the front axle at (x, y) heading ``psi``: one R_lidar
    beyond the target, on the line from the truck through it, or on the approach line on the
    final approach (``on_final_approach``); the target itself once the truck has passed it
    (to come back). phi_g stays the target's approach direction."""
    to_goal = np.array([target.x - x, target.y - y])
    along = np.array([math.cos(target.phi_g), math.sin(target.phi_g)])
    distance = float(np.hypot(*to_goal))
    if to_goal @ along <= 0.0 or distance < 1e-6:
        return target
    if on_final_approach(target, x, y, psi, settings):
        ahead = settings.R_lidar * along
    else:
        ahead = settings.R_lidar * to_goal / distance
    return replace(target, x=target.x + ahead[0], y=target.y + ahead[1])


def weights(target: Goal, x: float, y: float, psi: float, settings: PlannerSettings) -> Weights:
    """The weights of a step from the front axle at (x, y) heading ``psi``: the settings'
    weights, with w_I2 raised to ``w_I2_approach`` on the final approach."""
    w = settings.weights
    if not on_final_approach(target, x, y, psi, settings) or w.w_I2 >= settings.w_I2_approach:
        return w
    return replace(w, w_I2=settings.w_I2_approach)
