"""Which openings the truck can steer into (paper section 2, Fig. 3: OP1 and OP4 are infeasible).

At speed U the truck cannot turn tighter than R(U) = max(L/tan(delta_max), U^2/a_y,max), the
larger of the steering limit and the rear tyre lift-off limit. A forward arc of radius at least
R(U) that starts at the sensor along the heading reaches exactly the points outside both turning
circles (radius R(U), centres R(U) to the left and to the right of the sensor). An opening is
feasible if some point of it lies outside both circles, i.e. the opening is not covered by the two
turning disks. Everything here is in the sensor frame (x along the heading).

An opening outside the circles may still be out of reach through the sub-regions that lead to
it: the truck has to turn towards it inside them (a wall close ahead leaves no room for an
80 m turn at 20 m/s). A forward path with curvature at most 1/R meets each ray from the sensor
at polar angle theta no nearer than the turning circle does, 2 R sin(theta); the sub-regions of
a sequence fanning out from the sensor are star-shaped around it. So if the tightest turn
leaves them before its polar angle reaches the opening, no path reaches it. Braking shrinks R
on the way: the tightest turn is taken with the truck braking at ``brake_decel`` from the
start (more than the truck can do while turning, so the test errs towards reachable).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["reachable", "turn_reaches"]


def _inside_interval(
    p0: np.ndarray, d: np.ndarray, centre: np.ndarray, radius: float
) -> np.ndarray:
    """Per segment p0 + t d, the (t_lo, t_hi) of its part inside the disk (lo > hi: none)."""
    w = p0 - centre
    a = np.einsum("ij,ij->i", d, d)
    b = 2.0 * np.einsum("ij,ij->i", d, w)
    k = np.einsum("ij,ij->i", w, w) - radius**2
    disc = b**2 - 4.0 * a * k
    root = np.sqrt(np.maximum(disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        lo, hi = (-b - root) / (2.0 * a), (-b + root) / (2.0 * a)
    point = a <= 1e-18  # a zero-length edge: inside iff its point is
    empty = (disc <= 0.0) & ~point
    lo = np.where(point, np.where(k < 0.0, 0.0, 1.0), np.where(empty, 1.0, lo))
    hi = np.where(point, np.where(k < 0.0, 1.0, 0.0), np.where(empty, 0.0, hi))
    return np.column_stack([lo, hi])


def reachable(polygons: Sequence[np.ndarray], turning_radius: float) -> list[bool]:
    """For each convex polygon, True if some point of it lies outside both turning disks.

    A polygon is covered by the two disks exactly when each of its edges is: from a point of the
    polygon outside both disks, moving along x away from the sensor keeps it outside until it
    meets an edge.
    """
    if not polygons:
        return []
    p0 = np.concatenate(polygons)
    sizes = np.array([len(p) for p in polygons])
    owner = np.repeat(np.arange(len(polygons)), sizes)
    start = np.cumsum(sizes) - sizes
    local = np.arange(len(p0)) - start[owner]
    p1 = p0[start[owner] + (local + 1) % sizes[owner]]
    d = p1 - p0
    left = _inside_interval(p0, d, np.array([0.0, turning_radius]), turning_radius)
    right = _inside_interval(p0, d, np.array([0.0, -turning_radius]), turning_radius)
    overlap = np.maximum(left[:, 0], right[:, 0]) <= np.minimum(left[:, 1], right[:, 1])
    joint = (
        overlap
        & (np.minimum(left[:, 0], right[:, 0]) <= 0.0)
        & (np.maximum(left[:, 1], right[:, 1]) >= 1.0)
    )
    covered = (
        ((left[:, 0] <= 0.0) & (left[:, 1] >= 1.0))
        | ((right[:, 0] <= 0.0) & (right[:, 1] >= 1.0))
        | joint
    )
    uncovered = np.bincount(owner, weights=~covered, minlength=len(polygons))
    return (uncovered > 0).tolist()


def tightest_turn(
    speed: float,
    radii: Callable[[np.ndarray], np.ndarray],
    decel: float,
    side: float,
    length: float,
    step: float = 0.5,
) -> np.ndarray:
    """Points (n, 2) of the tightest braking turn to ``side`` (+1 left, -1 right) from the
    sensor along the heading, every ``step`` m, up to ``length`` m or half a turn."""
    d = np.arange(step, length + step, step)
    speeds = np.sqrt(np.maximum(speed * speed - 2.0 * decel * (d - step), 0.0))
    curvature = side / radii(speeds)
    psi = np.concatenate(([0.0], np.cumsum(curvature * step)))[:-1]
    inside = np.abs(psi) < np.pi
    x, y = np.cumsum(np.cos(psi) * step), np.cumsum(np.sin(psi) * step)
    return np.column_stack((x, y))[inside]


def turn_reaches(
    regions: Sequence[tuple[np.ndarray, np.ndarray]],
    span: tuple[float, float],
    turn: np.ndarray,
    tol: float,
) -> bool:
    """Whether ``turn`` reaches the polar angles ``span`` (the opening, last of ``regions``)
    before it leaves the union of ``regions`` (normals, offsets; each holding the sensor) by
    more than ``tol``."""
    if span[0] <= 0.0 <= span[1] or len(turn) == 0:
        return True
    theta = np.arctan2(turn[:, 1], turn[:, 0])
    arrived = (theta >= span[0]) if span[0] > 0.0 else (theta <= span[1])
    inside = np.zeros(len(turn), dtype=bool)
    for normals, offsets in regions:
        inside |= np.all(turn @ normals.T <= offsets + tol, axis=1)
    first_out = np.argmin(inside) if not inside.all() else len(turn)
    first_in = np.argmax(arrived) if arrived.any() else len(turn)
    return bool(first_in < first_out)
