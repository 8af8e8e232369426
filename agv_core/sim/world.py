"""The world the truck drives in: real obstacle polygons, its footprint, collisions, clearance.

Collisions use the obstacles as they are, not inflated by the planner's safety margin: the
truck's footprint rectangle at the plant's pose touching an obstacle polygon is a collision.
An obstacle may move at a constant velocity from t = 0; ``World.at(t)`` is the world at time t.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import Polygon

from agv_core.vehicle.params import VehicleParams


def footprint(front_x: float, front_y: float, psi: float, vehicle: VehicleParams) -> Polygon:
    """The truck's body rectangle with its front axle centre at (front_x, front_y), heading psi."""
    ahead = vehicle.front_overhang
    behind = vehicle.length - vehicle.front_overhang
    half = vehicle.width / 2.0
    c, s = math.cos(psi), math.sin(psi)
    corners = [(ahead, half), (-behind, half), (-behind, -half), (ahead, -half)]
    return Polygon([(front_x + c * a - s * b, front_y + s * a + c * b) for a, b in corners])


@dataclass(frozen=True)
class World:
    """Obstacle polygons at t = 0 and their constant velocities [m/s, world frame] (immutable;
    edit by building a new World). ``velocities`` is empty (all at rest) or one per obstacle."""

    obstacles: tuple[Polygon, ...] = ()
    velocities: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        if self.velocities and len(self.velocities) != len(self.obstacles):
            raise ValueError(
                f"World: {len(self.velocities)} velocities for {len(self.obstacles)} obstacles"
            )
        shapes = np.empty(len(self.obstacles), dtype=object)
        shapes[:] = self.obstacles
        shapely.prepare(shapes)
        object.__setattr__(self, "_shapes", shapes)

    @property
    def moving(self) -> bool:
        """Whether any obstacle has a non-zero velocity."""
        return any(vx != 0.0 or vy != 0.0 for vx, vy in self.velocities)

    def velocity(self, index: int) -> tuple[float, float]:
        return self.velocities[index] if self.velocities else (0.0, 0.0)

    def at(self, t: float) -> World:
        """The obstacles at time ``t`` [s]: each translated by its velocity times t (the same
        velocities, so ``at(t1).at(t2)`` is ``at(t1 + t2)``)."""
        if not self.moving:
            return self
        moved = tuple(
            affinity.translate(p, vx * t, vy * t) if vx or vy else p
            for p, (vx, vy) in zip(self.obstacles, self.velocities, strict=True)
        )
        return World(moved, self.velocities)

    def colliding(self, body: Polygon) -> tuple[int, ...]:
        """Indices of the obstacles the polygon ``body`` touches."""
        return tuple(int(i) for i in np.flatnonzero(shapely.intersects(self._shapes, body)))

    def clearance(self, body: Polygon) -> float:
        """Distance from ``body`` to the nearest obstacle [m] (inf without obstacles)."""
        if not self.obstacles:
            return math.inf
        return float(shapely.distance(self._shapes, body).min())

    def contains_point(self, x: float, y: float) -> tuple[int, ...]:
        point = shapely.Point(x, y)
        return tuple(int(i) for i in np.flatnonzero(shapely.covers(self._shapes, point)))

    def replace_obstacle(self, index: int, polygon: Polygon) -> World:
        obstacles = list(self.obstacles)
        obstacles[index] = polygon
        return World(tuple(obstacles), self.velocities)
