"""Turning at an intersection: slow down, plan short, and follow a corridor round the corner.

The paper's planner sees a side road only once the truck is at the corner: the kerbs hide it,
so on approach every sequence leads straight on and the OCP speeds up towards the aim point.
At the corner the truck is then too fast for a turn as tight as the road's (at 4 m/s and more
its wheels also turn at s_max = 5 deg/s, 6 s from straight to full lock), and the fan of thin
sub-regions round the sensor (paper Fig. 3) makes the turn 5-6 phases long.

A turn ahead is told from the target alone (a point passed along phi_g): the *corner* is where
the truck's heading line meets the target's approach line. With the truck ``s_c`` before the
corner and the target ``u_c`` after it, the widest arc that joins the two lines without passing
either point has the radius min(s_c, u_c) / tan(|dpsi| / 2), dpsi = phi_g - psi. A sharp turn
(``turning``) is one of more than ``TURN_ANGLE_DEG`` whose widest arc is under ``TURN_RADIUS``:
a side road ahead, not a bend of the road the truck is on. During one (``U_turn`` > 0, the
target within R_lidar), the step's plans must end no faster than ``U_turn`` (Eq. 11) and no
farther than ``TURN_LEAD`` before the corner, at least ``TURN_RANGE_MIN`` from the start
(Eq. 12): the truck arrives at the corner at turning speed whatever it has seen, and the
closed loop offers a corridor round the corner (``regions.turn_corridor``) as soon as the scan
shows the side road.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from agv_core.planning.plan import Goal
from agv_core.planning.settings import PlannerSettings

__all__ = [
    "TURN_ANGLE_DEG",
    "TURN_LEAD",
    "TURN_RADIUS",
    "TURN_RANGE_MIN",
    "Corner",
    "corner",
    "settings_for",
    "turning",
]

TURN_ANGLE_DEG = 45.0  # a turn of more than this from the heading to phi_g may be sharp
TURN_RADIUS = 30.0  # [m]: ... if the widest arc that makes it is smaller than this
TURN_LEAD = 8.0  # [m]: plans end this far before the corner (a lane-centre turning radius)
TURN_RANGE_MIN = 15.0  # [m]: but may reach this far (a quarter turn at full lock and the body)


@dataclass(frozen=True)
class Corner:
    """Where the heading line from the truck meets the target's approach line.

    ``before``: the truck's distance to it along its heading (negative once past it);
    ``after``: the target's distance from it along phi_g; ``angle``: phi_g - psi, wrapped
    to (-pi, pi]; ``radius``: the widest arc from the heading line to the approach line that
    starts after the truck and ends before the target [m] (0 if there is none).
    """

    before: float
    after: float
    angle: float
    radius: float


def corner(target: Goal, x: float, y: float, psi: float) -> Corner | None:
    """The corner of a turn from the front axle at (x, y) heading ``psi`` onto the target's
    approach line; None if the two lines are parallel."""
    heading = np.array([math.cos(psi), math.sin(psi)])
    along = np.array([math.cos(target.phi_g), math.sin(target.phi_g)])
    lines = np.column_stack([heading, -along])
    if abs(np.linalg.det(lines)) <= 1e-6:
        return None
    offset = np.array([target.x - x, target.y - y])
    before, back = (float(v) for v in np.linalg.solve(lines, offset))
    angle = math.atan2(math.sin(target.phi_g - psi), math.cos(target.phi_g - psi))
    radius = max(0.0, min(before, -back)) / math.tan(abs(angle) / 2)
    return Corner(before, -back, angle, radius)


def turning(
    target: Goal, x: float, y: float, psi: float, settings: PlannerSettings
) -> Corner | None:
    """The corner of the sharp turn ahead of the front axle at (x, y) heading ``psi``, or
    None: ``U_turn`` > 0, the target within R_lidar, the turn more than TURN_ANGLE_DEG and
    its widest arc under TURN_RADIUS."""
    if settings.U_turn <= 0.0 or math.hypot(target.x - x, target.y - y) >= settings.R_lidar:
        return None
    c = corner(target, x, y, psi)
    if c is None or abs(c.angle) <= math.radians(TURN_ANGLE_DEG) or c.radius >= TURN_RADIUS:
        return None
    return c


def settings_for(
    target: Goal, x: float, y: float, psi: float, settings: PlannerSettings
) -> PlannerSettings:
    """The settings of a step from the front axle at (x, y) heading ``psi``: during a sharp
    turn (``turning``) U_threshold lowered to ``U_turn`` and R_lidar (Eq. 12) to the corner's
    distance less TURN_LEAD, at least TURN_RANGE_MIN; else ``settings`` as they are."""
    c = turning(target, x, y, psi, settings)
    if c is None:
        return settings
    reach = min(max(c.before - TURN_LEAD, TURN_RANGE_MIN), settings.R_lidar)
    return replace(settings, U_threshold=min(settings.U_threshold, settings.U_turn), R_lidar=reach)
