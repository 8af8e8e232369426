"""A plan checked against where the moving obstacles will be at each of its times.

The closed loop shrinks the scan to what each tracked moving obstacle may sweep while the truck
could meet it (``sensing.tracking.predicted_scan``), so the region pipeline and the OCP stay as
in the paper. That sweep is the union over a time window: where an obstacle crosses the road
ahead, it can close the road for every plan, although a plan passes each place at one time
only. When no candidate keeps to the swept region, a converged one may still be driven if, at
each of its own times, it keeps out of the obstacles where they are predicted then:

- the body circles (``footprint.body_circles``) stay at least ``clearance`` from each moving
  obstacle's seen points moved on by its velocity estimate, widened by ``widening`` now and by
  ``spread`` per second of prediction (the estimate's error grows into a position error);
- the front axle point stays in the safe area of the scan as seen, before the sweeps
  (``regions.processor.safe_area``), within ``tolerance``: clear of every seen obstacle, where
  each stands now, by the margin.

This is the time-dependent keep-out of docs/regions.md ("Moving obstacles") as an acceptance
test, not as OCP constraints: the OCP still plans in the swept region.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

from agv_core.planning.footprint import Circles, centres
from agv_core.planning.plan import Trajectory

CHECK_STEP = 0.025  # [s]: at 40 m/s closing speed the obstacles move 1 m between checks


@dataclass(frozen=True, eq=False)
class MovingObstacle:
    """A moving obstacle at the plan's start: its seen points (world frame, (n, 2)), its
    velocity estimate [m/s] and how much its predicted position is widened then [m]."""

    points: np.ndarray
    velocity: tuple[float, float]
    widening: float = 0.0


@dataclass(frozen=True, eq=False)
class KeepOut:
    """What a plan keeps out of (module docstring): the moving obstacles, the safe area seen
    (a shapely geometry, world frame), the circles that cover the body, the clearance [m]
    from a circle's edge to an obstacle, and the widening rate ``spread`` [m/s]."""

    moving: tuple[MovingObstacle, ...]
    safe_area: shapely.Geometry
    circles: Circles
    clearance: float
    spread: float
    tolerance: float = 0.0

    def gap(self, trajectory: Trajectory) -> float:
        """The least distance [m], every ``CHECK_STEP`` over the plan, by which the body circles
        keep out of the moving obstacles' predicted positions, beyond ``clearance`` and the
        widening (negative: they enter)."""
        t = np.linspace(0.0, trajectory.T_p, int(np.ceil(trajectory.T_p / CHECK_STEP)) + 1)
        x, y, psi = (trajectory.at(t, name) for name in ("x", "y", "psi"))
        body = centres(x, y, psi, self.circles.offsets)  # (n_circles, n_t, 2)
        least = np.inf
        for obstacle in self.moving:
            moved = obstacle.points[None, :, :] + t[:, None, None] * np.asarray(obstacle.velocity)
            apart = body[:, :, None, :] - moved[None, :, :, :]
            distance = np.sqrt(np.min(np.sum(apart**2, axis=-1), axis=(0, 2)))
            needed = self.circles.radius + self.clearance + obstacle.widening + self.spread * t
            least = min(least, float(np.min(distance - needed)))
        return least

    def inside(self, trajectory: Trajectory) -> bool:
        """Whether the front axle point stays in the safe area seen, within ``tolerance``."""
        area = self.safe_area.buffer(self.tolerance) if self.tolerance > 0.0 else self.safe_area
        return bool(np.all(shapely.contains_xy(area, trajectory.x, trajectory.y)))

    def clear(self, trajectory: Trajectory) -> bool:
        """Whether the plan keeps out of both (module docstring)."""
        return self.inside(trajectory) and self.gap(trajectory) >= 0.0
