"""The world the truck drives in: real obstacle polygons, its footprint, collisions, clearance.

Collisions use the obstacles as they are, not inflated by the planner's safety margin: the
truck's footprint rectangle at the plant's pose touching an obstacle polygon is a collision.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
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
    """Obstacle polygons (immutable; edit by building a new World)."""

    obstacles: tuple[Polygon, ...] = ()

    def __post_init__(self) -> None:
        shapes = np.empty(len(self.obstacles), dtype=object)
        shapes[:] = self.obstacles
        shapely.prepare(shapes)
        object.__setattr__(self, "_shapes", shapes)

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
        return World(tuple(obstacles))
