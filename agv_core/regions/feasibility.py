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
leaves them before its polar angle reaches the opening, no path reaches it.

Braking shrinks R on the way, but a braking truck unloads its rear axle and may turn less
hard before a rear tyre lifts off (paper Eq. 23). So the test tries a family of braking
turns, one per braking level from none to the hardest the envelope allows (Eq. 9), each built
up at the jerk limit (Eq. 10) from the current acceleration and turning as tight as the
lift-off limit at that braking and the lowest speed there allow; the opening is reachable if
any of them reaches it. A braking turn tightens as it slows and may curl up short of an
opening: past the point where its polar angle stops growing it bounds nothing, and a turn that
curls up inside the sub-regions leaves the opening reachable. (The family is not a proof that
no braking profile gets there; docs/regions.md gives the check against the planner's OCP.)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

_EDGE_EPS = 1e-9  # [share of an edge]: rounding where an edge touches a circle

__all__ = ["bounding", "braking_speeds", "braking_turns", "reachable", "turns_reach"]


def _inside_interval(
    p0: np.ndarray, d: np.ndarray, centre: np.ndarray, radius: float
) -> np.ndarray:
    """Per segment p0 + t d, the (t_lo, t_hi) of its part inside the disk (lo > hi: none).

    ``centre`` is the disk's centre, or one per segment (n, 2)."""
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
    centres = np.repeat([[0.0, turning_radius], [0.0, -turning_radius]], len(p0), axis=0)
    both = _inside_interval(np.vstack([p0, p0]), np.vstack([d, d]), centres, turning_radius)
    left, right = both[: len(p0)], both[len(p0) :]  # both disks at once
    eps = _EDGE_EPS  # the sensor's own point lies on both circles
    overlap = np.maximum(left[:, 0], right[:, 0]) <= np.minimum(left[:, 1], right[:, 1]) + eps
    joint = (
        overlap
        & (np.minimum(left[:, 0], right[:, 0]) <= eps)
        & (np.maximum(left[:, 1], right[:, 1]) >= 1.0 - eps)
    )
    covered = (
        ((left[:, 0] <= eps) & (left[:, 1] >= 1.0 - eps))
        | ((right[:, 0] <= eps) & (right[:, 1] >= 1.0 - eps))
        | joint
    )
    uncovered = np.bincount(owner, weights=~covered, minlength=len(polygons))
    return (uncovered > 0).tolist()


def braking_speeds(
    speed: float, t: np.ndarray, decels: np.ndarray, jerk: float, accel: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Speed and deceleration (levels, len(t)) at times ``t`` when the acceleration goes from
    ``accel`` to ``-decels[i]`` (m/s^2) at ``jerk`` (m/s^3) and stays there, to a stop."""
    decels = np.asarray(decels, dtype=float)[:, None]
    t_ramp = np.abs(accel + decels) / jerk
    rate = np.where(accel > -decels, -jerk, jerk)
    ramp = np.minimum(t[None, :], t_ramp)
    a = accel + rate * ramp
    u = speed + accel * ramp + 0.5 * rate * ramp**2 + a * (t[None, :] - ramp)
    stopped = np.logical_or.accumulate(u <= 0.0, axis=1)
    return np.where(stopped, 0.0, u), np.where(stopped, 0.0, -a)


def braking_turns(
    speeds: np.ndarray, radii: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Left turns from the sensor along the heading, one per row of ``speeds`` (m/s, every
    ``dt`` s) turning at ``radii``: points (levels, n, 2) and whether each is within half a
    turn. A turn ends where its truck stops. The right turns are their mirror images."""
    ds = speeds * dt
    psi = np.cumsum(ds / radii, axis=1) - ds / radii
    points = np.stack((np.cumsum(ds * np.cos(psi), axis=1), np.cumsum(ds * np.sin(psi), axis=1)), 2)
    return points, (psi < np.pi) & (speeds > 0.0)


def bounding(theta: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Per left turn (rows of polar angles ``theta``), the points up to where its polar angle
    stops growing or it passes half a turn: where it bounds the other paths. Mirrored, the
    same points bound for the right turn."""
    growing = np.concatenate(
        (np.ones((len(theta), 1), dtype=bool), np.diff(theta, axis=1) > -1e-12), axis=1
    )
    return np.logical_and.accumulate(growing & valid, axis=1)


def turns_reach(
    sweep: np.ndarray, keep: np.ndarray, inside: np.ndarray, span: tuple[float, float]
) -> bool:
    """Whether one of the turns may reach the polar angles ``span`` (an opening off to one
    side). Per turn (rows): ``sweep`` its polar angle, signed towards that side, ``keep`` its
    bounding points, ``inside`` which lie in the sub-regions leading there. A turn rules the
    opening out only if it leaves those sub-regions before it arrives, both while it bounds; one
    that curls up short of the span inside them leaves it reachable."""
    if span[0] <= 0.0 <= span[1] or sweep.shape[1] == 0:
        return True
    target = span[0] if span[0] > 0.0 else -span[1]
    n = sweep.shape[1]
    arrived = keep & (sweep >= target)
    left = keep & ~inside
    first_in = np.where(arrived.any(axis=1), arrived.argmax(axis=1), n)
    first_out = np.where(left.any(axis=1), left.argmax(axis=1), n)
    return bool(((first_in < first_out) | (first_out == n)).any())
