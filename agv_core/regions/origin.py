"""Where the partition's sweep starts when the truck stands on the edge of the safe area.

The partition sweeps the safe area with rays from one point (``partition``). From the sensor
itself that works while the sensor lies well inside the safe area. A truck driving a corridor
whose free width is just over twice the margin stands within centimetres of the margin's
boundary, or just outside it (the boundary also carries the simplification tolerance and the
LIDAR's allowances): rays from there through the boundary's vertices next to it fan out at
shallow angles along the whole corridor, and cut the band ahead into slivers, each only a few
centimetres wide across the truck's path, none of which contains the truck.

So when the sensor lies within ``START_INSET`` (0.5 m) of the safe area's boundary (or outside
it, by at most ``START_REACH``, 0.5 m), the sweep starts at the nearest point that far inside
the safe area and not behind the sensor instead (half or a quarter as far inside where the band
is narrower than twice that). The sub-regions are the same kind of convex
pieces, with their apex at that point; they still lie in the safe area. The first
sub-region is then the one nearest to the truck (of those within 5 cm of it, the one that
holds the heading from that point, else the largest): the truck stands in it, or a few
centimetres outside the safe area next to it, and the OCP's soft region rows take that up
(the initial node is fixed, only the later ones count). Everything here is in the sensor
frame.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from shapely.geometry import MultiPolygon, Point, Polygon, box
from shapely.ops import nearest_points

from agv_core.regions.partition import Cell

__all__ = ["shifted", "sweep_origin"]

START_INSET = 0.5  # [m]: how far inside the safe area the sweep starts
START_REACH = 0.5  # [m]: how far outside the safe area the truck may stand for that
_INSETS = (1.0, 0.5, 0.25)  # shares of START_INSET tried, deepest first
_AHEAD = box(0.0, -1e4, 1e4, 1e4)  # not behind the sensor: the sweep keeps its field of view


def sweep_origin(
    safe: Polygon | MultiPolygon, inset: float = START_INSET, reach: float = START_REACH
) -> np.ndarray:
    """The point the sweep starts from: the sensor (0, 0) if it lies at least ``inset`` inside
    ``safe``; else the point nearest to it at least ``share x inset`` inside (shares 1, 0.5,
    0.25) and not behind it, if that lies within ``reach`` + ``inset`` of it; else the sensor
    (a truck deep inside the margin keeps the processor's first-sub-region rule)."""
    sensor = Point(0.0, 0.0)
    if inset <= 0.0 or safe.is_empty:
        return np.zeros(2)
    boundary_distance = safe.boundary.distance(sensor)
    inside = safe.contains(sensor)
    if inside and boundary_distance >= inset - 1e-9:
        return np.zeros(2)
    if not inside and safe.distance(sensor) > reach:
        return np.zeros(2)
    for share in _INSETS:
        inner = safe.buffer(-share * inset, join_style="mitre").intersection(_AHEAD)
        if inner.is_empty:
            continue
        near = nearest_points(inner, sensor)[0]
        point = np.array([near.x, near.y])
        if np.hypot(*point) <= reach + inset:
            return point
    return np.zeros(2)


def shifted(cells: Sequence[Cell], origin: np.ndarray) -> list[Cell]:
    """Cells partitioned around ``origin`` (their frame: the sensor frame less ``origin``) in
    the sensor frame: vertices moved by ``origin``, offsets by normal . origin. Their angles,
    rays and depths stay those of the sweep around ``origin``."""
    if not np.any(origin):
        return list(cells)
    return [
        c._replace(vertices=c.vertices + origin, offsets=c.offsets + c.normals @ origin)
        for c in cells
    ]
