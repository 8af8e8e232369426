"""Random clutter around a pose: boxes, circles, regular polygons, L and U shapes.

The region processor's property tests and ``bench/regions.py`` draw their fields here (the
corridor fields of the sweeps are ``agv_core.sim.fields``). Every convex corner is at least
90 deg, so the safety margin's mitred corners stay within their limit.
"""

from __future__ import annotations

import numpy as np
from shapely.geometry import Point, Polygon

from agv_core.sensing import box, circle, polygon


def _placed(local: np.ndarray, centre: np.ndarray, angle: float) -> Polygon:
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    return polygon(local @ rot.T + centre)


def random_obstacle(rng: np.random.Generator, centre: np.ndarray) -> Polygon:
    """A box, circle, regular polygon (>= 4 sides), L or U: every convex corner >= 90 deg."""
    kind = rng.integers(5)
    size = rng.uniform(1.0, 12.0)
    angle = rng.uniform(0, 2 * np.pi)
    if kind == 0:
        return box(centre, size, rng.uniform(0.5, 1.0) * size, angle)
    if kind == 1:
        return circle(centre, 0.5 * size, n=int(rng.integers(12, 33)))
    if kind == 2:
        k = int(rng.integers(4, 9))
        phi = angle + np.arange(k) * 2 * np.pi / k
        return polygon(centre + 0.5 * size * np.column_stack([np.cos(phi), np.sin(phi)]))
    t = rng.uniform(0.2, 0.4) * size
    if kind == 3:
        local = np.array([[0, 0], [size, 0], [size, t], [t, t], [t, size], [0, size]])
    else:
        local = np.array(
            [
                [0, 0],
                [size, 0],
                [size, size],
                [size - t, size],
                [size - t, t],
                [t, t],
                [t, size],
                [0, size],
            ]
        )
    return _placed(local - 0.5 * size, centre, angle)


def random_field(
    seed: int,
    n: int,
    pose: tuple[float, float, float],
    spread: float = 110.0,
    clearance: float = 3.0,
) -> list[Polygon]:
    """``n`` obstacles within ``spread`` of the pose (some cross the range), none on the sensor."""
    rng = np.random.default_rng(seed)
    sensor = Point(pose[0], pose[1])
    out: list[Polygon] = []
    while len(out) < n:
        r = spread * np.sqrt(rng.uniform(0.0, 1.0))
        a = rng.uniform(0, 2 * np.pi)
        obs = random_obstacle(rng, np.array([pose[0] + r * np.cos(a), pose[1] + r * np.sin(a)]))
        if obs.distance(sensor) > clearance:
            out.append(obs)
    return out
