"""The truck's footprint in the OCP: the paper's point, or circles that cover the body.

The paper (Eq. 4, 22) keeps the front axle point in the sub-regions, which the processor has
eroded by margin = half the truck's width W / 2 + a buffer: a point inside is at least the margin
from every seen obstacle. The body reaches ``front_overhang`` ahead of that point and the rest of
``length`` behind it; in a tight turn the rear swings out further than the margin covers.

``footprint = "body"`` covers the body rectangle (length L, width W) by n circles on its axis,
each over a length L / n of it: radius r = sqrt((L / 2n)^2 + (W / 2)^2), centres at
d_j = front_overhang - (j + 1/2) L / n ahead of the front axle point (negative: behind), and
keeps every centre in the rows of a sub-region of the sequence, as the point. Each sub-region
lies in the safe area, so each circle, and with them the body, keeps at least
margin - r = buffer - ``excess`` from every seen obstacle, excess = r - W / 2 (0.24 m for 3
circles on the 4.6 x 2.2 m truck: 0.26 m of the 0.5 m buffer stay). The rows are not shrunk by
the excess: a sub-region's rows are mostly the partition's cuts between neighbouring sub-regions,
not obstacle lines, and shrunk they leave nothing of the slivers a narrow band is cut into
(docs/decisions.md, "Body footprint"). To keep the whole buffer, raise the processor's
``margin_buffer`` by the excess, which erodes the obstacle lines only.

Which sub-region binds which rear circle at which node is chosen from the solve's initial guess
(``body_rows``); any choice keeps the clearance above, only its feasibility depends on it. Two
exceptions near the start: behind the start line no sub-region binds a rear circle
(``behind_start``), and the first sub-region's rows that the start point lies outside of are
moved out to hold it, by at most 0.5 m (``holding_start``), for the rear circles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

from agv_core.vehicle.params import VehicleParams

if TYPE_CHECKING:
    from agv_core.planning.settings import PlannerSettings

# [m]: the processor starts its sweep up to 0.5 m inside the safe area from a truck on its
# edge, so the first sub-region may miss the start by that much (regions/origin.py).
START_HOLD = 0.5
LET_OFF = 10.0  # [m per m] behind the start line: more than any sub-region row's slope
LINE_SMOOTHING = 0.02  # [m]: the let-off 1 m ahead of the line is 10 x 0.02^2 / 4 = 1 mm
Footprint = Literal["point", "body"]
FOOTPRINTS: tuple[Footprint, ...] = ("point", "body")


@dataclass(frozen=True)
class Circles:
    """Circles on the body's axis: ``offsets`` [m] ahead of the front axle point (front
    first), one ``radius`` [m], and ``excess`` [m], by how much the radius exceeds the half
    width the processor's margin covers (r - W / 2)."""

    offsets: tuple[float, ...]
    radius: float
    excess: float


def footprint_circles(settings: PlannerSettings, vehicle: VehicleParams) -> Circles | None:
    """The body circles of the ``"body"`` footprint, None for the paper's point."""
    if settings.footprint == "point":
        return None
    return body_circles(vehicle, settings.body_circles)


def body_circles(vehicle: VehicleParams, n: int) -> Circles:
    """The n circles that cover the body rectangle of ``vehicle`` (module docstring)."""
    if n < 1:
        raise ValueError(f"body_circles: n must be >= 1, got {n}")
    share = vehicle.length / n
    half = vehicle.width / 2.0
    offsets = tuple(vehicle.front_overhang - (j + 0.5) * share for j in range(n))
    radius = math.hypot(share / 2.0, half)
    return Circles(offsets, radius, radius - half)


def centres(
    x: np.ndarray, y: np.ndarray, psi: np.ndarray, offsets: tuple[float, ...]
) -> np.ndarray:
    """Circle centres (n_circles, n_points, 2) of the poses (x, y, psi): the front axle point
    moved d_j along the heading."""
    d = np.asarray(offsets, float)[:, None]
    return np.stack((x + d * np.cos(psi), y + d * np.sin(psi)), axis=-1)


def _distance_out(rows: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Largest signed distance of ``point`` outside each set of rows (n_sets, n_lines, 3)."""
    return np.max(rows[..., 0] * point[0] + rows[..., 1] * point[1] - rows[..., 2], axis=-1)


def behind_start(q):
    """How far [m] the rows of a rear circle whose centre lies ``q`` metres ahead of the
    start line are let off: ``LET_OFF`` times a smooth max(0, -q) (within ``LINE_SMOOTHING``
    of the line). Behind the line lies what the LIDAR at the front does not see, where the
    body stands at the start; there no sub-region binds it. Works on numbers and CasADi
    expressions alike."""
    return 0.5 * LET_OFF * ((q * q + LINE_SMOOTHING**2) ** 0.5 - q)


def holding_start(rows: np.ndarray) -> np.ndarray:
    """The first sub-region's rows (local frame: the start's front axle point at the origin),
    each moved out to hold the start point if it does not, by at most ``START_HOLD``."""
    out = np.array(rows, float)
    out[:, 2] += np.clip(-out[:, 2], 0.0, START_HOLD)
    return out


def body_rows(regions: np.ndarray, X: np.ndarray, n_col: int, circles: Circles) -> np.ndarray:
    """The rows that bind each rear circle (all but the first) at each node but node 0:
    (n_nodes - 1, n_circles - 1, n_lines, 3), chosen from the guess's states ``X``.

    ``regions`` are the phases' rows (local frame, the start at the origin). A rear circle at
    a node of phase i is bound by the rows of the phase 0..i that its guessed centre
    leaves least (the latest of equal ones): near a switch the rear is still in the sub-region
    the front has left. The first sub-region's rows are moved out to hold the start point
    (``holding_start``): the rear circles pass where the front axle was, and the first
    sub-region's apex may lie up to 0.5 m beside it. A centre behind the start line (the
    line through the start's front axle point square to its heading, which the sensor at the
    front does not see past) is let off in the OCP (``behind_start``), whatever rows it has.
    """
    n_phases, n_lines = regions.shape[:2]
    regions = np.array(regions, float)
    regions[0] = holding_start(regions[0])
    rear = circles.offsets[1:]
    n_free = X.shape[1] - 1
    out = np.zeros((n_free, len(rear), n_lines, 3))
    out[..., 2] = 1.0
    if not rear:
        return out
    c = centres(X[0, 1:], X[1, 1:], X[2, 1:], rear)  # (n_rear, n_free, 2)
    for node in range(1, n_free + 1):
        phase = min((node - 1) // n_col, n_phases - 1)
        for j in range(len(rear)):
            point = c[j, node - 1]
            out_by_phase = _distance_out(regions[: phase + 1], point)
            best = phase - int(np.argmin(out_by_phase[::-1]))
            out[node - 1, j] = regions[best]
    return out


def body_violation(rows: np.ndarray, X: np.ndarray, offsets: tuple[float, ...]) -> np.ndarray:
    """Largest violation [m] (>= 0) of the rear circles' rows (``body_rows``, let off behind
    the start line as in the OCP) at every node but node 0; ``X[:, 0]`` is the start."""
    rear = offsets[1:]
    if not rear:
        return np.zeros(X.shape[1] - 1)
    c = centres(X[0, 1:], X[1, 1:], X[2, 1:], rear)  # (n_rear, n_free, 2)
    cx, cy = np.moveaxis(c, 0, 1)[..., 0], np.moveaxis(c, 0, 1)[..., 1]  # (n_free, n_rear)
    q = (cx - X[0, 0]) * math.cos(X[2, 0]) + (cy - X[1, 0]) * math.sin(X[2, 0])
    d = rows[..., 0] * cx[..., None] + rows[..., 1] * cy[..., None] - rows[..., 2]
    d = d - behind_start(q)[..., None]
    return np.maximum(d.max(axis=(1, 2)), 0.0)


__all__ = [
    "FOOTPRINTS", "Circles", "Footprint", "behind_start", "body_circles", "body_rows",
    "body_violation",
    "centres",
]  # fmt: skip
