"""Which openings the truck can steer into (paper section 2, Fig. 3: OP1 and OP4 are infeasible).

At speed U the truck cannot turn tighter than R(U) = max(L/tan(delta_max), U^2/a_y,max), the
larger of the steering limit and the rear tyre lift-off limit. A forward arc of radius at least
R(U) that starts at the sensor along the heading reaches exactly the points outside both turning
circles (radius R(U), centres R(U) to the left and to the right of the sensor). An opening is
feasible if some point of it lies outside both circles, i.e. the opening is not covered by the two
turning disks. Everything here is in the sensor frame (x along the heading).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["reachable"]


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
