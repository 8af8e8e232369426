"""A lower bound on a candidate's cost J (Eq. 26-31) from its sequence alone, before any solve.

Every term of J but the goal, horizon and jerk terms has a floor of 0: psi_diff^2 (Eq. 27-28),
I1 (Eq. 29: 2 + tanh + tanh > 0), I2 and the steering parts of I3 (Eq. 30-31: squares) and the
slack penalty, with non-negative weights (``Weights`` refuses negative ones). What is left,
w_t T_p + w_goal s_T/s_0 (Eq. 26, s smoothed as in ``ocp._terminal_cost``) + w_I3 w_J E with
E the integral of J_x^2 (Eq. 31), is bounded below through where the plan can end by T_p: in
its last sub-region grown by the slack the comparator accepts (``max_region_violation``, Eq. 22
soft), within the LIDAR range (Eq. 12), each row met to the solver's tolerance, within the
distance ``reach(T_p)`` the truck covers at the fastest speed the envelope allows (Eq. 9, 10,
24, from the Eq. 3 speed and acceleration), and within the distance a jerk energy E can buy
(``jerk_energy``). With d(T, r) the distance from the goal to that set within r of the start,

    LB = min over T in [T_p_min, T_p_max], excess D of
         w_t T + w_goal sqrt(d(T, r)^2 + 1) / s_0 + w_I3 w_J E_min(T, D),
    r = REACH_MARGIN (U0 T + a0 T^2 / 2 + D), at most the reach,

is below the cost of every usable solution of the sequence's OCP, a local optimum included, and
a candidate whose bound is above a cost already found cannot be chosen by the comparator.

The reach is the one estimate in it: it counts the speed U, and the front axle point also moves
sideways (V + L_f r, Eq. 14), and the NLP keeps the envelope at its nodes only, so the reach is
taken ``REACH_MARGIN`` times the integrated speed. On the bench's drive a usable plan's end lay
at most 0.94 of the unmargined reach from its start (docs/planner.md, "Pruning").

The jerk term is exact on the NLP's own numbers, not an estimate: with LGR collocation of
degree N >= 3 per interval, a_x' is the polynomial through the J_x of the collocation points,
the quadrature integrates J_x^2, U and (T - s) a_x exactly, so the plan's distance integral is
U0 T + a0 T^2 / 2 + <(T - s)^2 / 2, J_x> and its end speed U0 + a0 T + <T - s, J_x>, and E is
the integral of J_x^2 the cost counts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agv_core.planning.ocp import GOAL_SMOOTHING
from agv_core.planning.settings import PlannerSettings
from agv_core.vehicle.envelope import a_x_max
from agv_core.vehicle.params import VehicleParams

ROW_TOLERANCE = 1e-2
"""How far a usable solution may miss a row [m, s, or the range row's ratio]: IPOPT's
acceptable_constr_viol_tol (1e-2, the loosest of its exits; a converged solve meets 1e-4, a
capped iterate ``candidates.FEASIBLE_TOL`` = 1e-3)."""
REACH_MARGIN = 1.02  # reach per integrated speed: sideways motion up to 0.2 U, node-only bounds
A_X_UPPER = 4.0  # the a_x state's upper bound [m/s^2] (``MultiPhaseOCP.bounds``)
REACH_DT = 0.02  # [s] step of the reach integration and of the T grid
BOX_SIDES = 32  # sides of the polygon drawn around the range disc (Eq. 12)
EXCESS_CELLS = 16  # cells of the distance excess D in ``lower_bound``, and one open above
EXCESS_SPAN = 0.05  # [cost] the cells span the D that jerk of up to this cost buys
JERK_SHARE = 0.99  # of E_min counted: T varies within a grid step


@dataclass(frozen=True)
class Reach:
    """Upper bounds on the distance from the start [m] a plan can end at, at times ``t`` [s]."""

    t: np.ndarray
    distance: np.ndarray


def reach(vehicle: VehicleParams, U0: float, a0: float, jerk: float, t_end: float) -> Reach:
    """The distance covered by ``t`` at the fastest speed: U' = a_x <= min(a_x,max(U), a0 +
    jerk t, A_X_UPPER) (Eq. 9, 10, 24), U <= U_max, times ``REACH_MARGIN``.

    a_x,max falls with U on [0, U_max], so Euler steps that take the acceleration at a step's
    start and its end speed for the whole step stay above the exact speed and distance.
    """
    n = max(math.ceil(t_end / REACH_DT), 1)
    t = REACH_DT * np.arange(n + 1)
    U, d = np.empty(n + 1), np.zeros(n + 1)
    U[0] = U0
    for k in range(n):
        a = min(float(a_x_max(U[k], vehicle.envelope)), a0 + jerk * t[k + 1], A_X_UPPER)
        U[k + 1] = min(U[k] + max(a, 0.0) * REACH_DT, vehicle.U_max)
        d[k + 1] = d[k] + max(U[k + 1], U[k]) * REACH_DT
    return Reach(t, REACH_MARGIN * d)


def step_reach(settings: PlannerSettings, vehicle: VehicleParams, xi0: np.ndarray) -> Reach:
    """The reach of one step from its Eq. (3) state; at constant speed U stays U0 (a_x = J_x =
    0)."""
    constant = settings.mode == "constant"
    a0 = 0.0 if constant else float(xi0[7])
    jerk = 0.0 if constant else vehicle.J_max
    return reach(vehicle, float(xi0[3]), a0, jerk, settings.T_p_max + 2 * ROW_TOLERANCE)


def disc_polygon(radius: float, sides: int = BOX_SIDES) -> np.ndarray:
    """(sides, 2) vertices, counter-clockwise, of a regular polygon around the disc of ``radius``
    about the origin (its edges touch the circle)."""
    outer = radius / math.cos(math.pi / sides)
    angles = 2 * math.pi * (np.arange(sides) + 0.5) / sides
    return outer * np.column_stack((np.cos(angles), np.sin(angles)))


def clip(polygon: np.ndarray, row: np.ndarray) -> np.ndarray:
    """The convex polygon cut by the half-plane a x + b y <= c (Sutherland-Hodgman)."""
    if len(polygon) == 0:
        return polygon
    side = polygon @ row[:2] - row[2]
    out = []
    for k in range(len(polygon)):
        p, q, fp, fq = polygon[k - 1], polygon[k], side[k - 1], side[k]
        if fq <= 0:
            if fp > 0:
                out.append(p + (q - p) * fp / (fp - fq))
            out.append(q)
        elif fp <= 0:
            out.append(p + (q - p) * fp / (fp - fq))
    return np.array(out).reshape(-1, 2)


def terminal_polygon(
    last_rows: np.ndarray, start: np.ndarray, range_: float, grow: float
) -> np.ndarray:
    """Vertices (counter-clockwise) of the rows ``last_rows`` (unit normals, A x + B y <= C)
    each moved out by ``grow`` [m], within a polygon around the disc of ``range_`` about
    ``start``; fewer than 3 if that set is empty."""
    polygon = disc_polygon(range_) + start
    for row in last_rows:
        polygon = clip(polygon, np.array([row[0], row[1], row[2] + grow]))
    return polygon


def _inside(polygon: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Whether each of the (n, 2) points is in the convex counter-clockwise polygon."""
    p, edge = polygon, np.roll(polygon, -1, axis=0) - polygon
    rel = points[:, None, :] - p[None, :, :]
    cross = edge[None, :, 0] * rel[..., 1] - edge[None, :, 1] * rel[..., 0]
    return np.all(cross >= -1e-9, axis=1)


def nearest(polygon: np.ndarray, point: np.ndarray) -> np.ndarray:
    """The point of the convex polygon nearest ``point``."""
    if _inside(polygon, point[None, :])[0]:
        return point
    edge = np.roll(polygon, -1, axis=0) - polygon
    t = np.sum((point - polygon) * edge, axis=1) / np.maximum(np.sum(edge**2, axis=1), 1e-300)
    on_edges = polygon + np.clip(t, 0.0, 1.0)[:, None] * edge
    return on_edges[np.argmin(np.hypot(*(on_edges - point).T))]


def distances_within(
    polygon: np.ndarray, goal: np.ndarray, start: np.ndarray, radii: np.ndarray
) -> np.ndarray:
    """For each radius, the distance from ``goal`` to the polygon's points within that radius of
    ``start`` (inf where there are none).

    The nearest point of the convex set polygon-and-disc is the polygon's nearest point if that
    lies in the disc; else it lies on the circle: where the circle crosses an edge, or the
    circle's point towards the goal if that is in the polygon."""
    q = nearest(polygon, goal)
    out = np.full(len(radii), math.hypot(*(q - goal)))
    far = math.hypot(*(q - start)) > radii
    if not np.any(far):
        return out
    rho = radii[far]
    to_goal = goal - start
    length = math.hypot(*to_goal)
    u = to_goal / length if length > 0 else np.array([1.0, 0.0])
    radial = start + rho[:, None] * u
    best = np.where(_inside(polygon, radial), np.abs(length - rho), np.inf)
    p, edge = polygon - start, np.roll(polygon, -1, axis=0) - polygon
    a = np.sum(edge**2, axis=1)[None, :]
    b = 2 * np.sum(p * edge, axis=1)[None, :]
    c = np.sum(p**2, axis=1)[None, :] - rho[:, None] ** 2
    disc = b**2 - 4 * a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    for sign in (-1.0, 1.0):
        t = (-b + sign * root) / (2 * np.maximum(a, 1e-300))
        ok = (disc >= 0) & (t >= 0) & (t <= 1)
        pts = start + p[None, :, :] + t[..., None] * edge[None, :, :]
        d = np.where(ok, np.hypot(pts[..., 0] - goal[0], pts[..., 1] - goal[1]), np.inf)
        best = np.minimum(best, np.min(d, axis=1))
    out[far] = best
    return out


def jerk_energy(T: np.ndarray, excess: np.ndarray, slack: np.ndarray) -> np.ndarray:
    """E_min: the least integral of J_x^2 over [0, T] (Eq. 10, 31) of a plan whose distance
    integral exceeds U0 T + a0 T^2 / 2 by ``excess`` [m] and whose end speed exceeds
    U0 + a0 T by at most ``slack`` [m/s] (Eq. 11: slack = U_end - U0 - a0 T).

    The least-norm J_x with <f, J> >= excess and <g, J> <= slack, f = (T - s)^2 / 2, g = T - s:
    ||f||^2 = T^5/20, <f, g> = T^4/8, ||g||^2 = T^3/3; one or both constraints active."""
    T, D, c = np.broadcast_arrays(np.asarray(T, float), excess, slack)
    ff, fg, gg = T**5 / 20, T**4 / 8, T**3 / 3
    both = 320 * D**2 / T**5 - 240 * D * c / T**4 + 48 * c**2 / T**3
    braking = c * fg / gg  # the excess of the least braking jerk
    out = np.where((c < 0) & (braking >= D), c**2 / gg, both)
    out = np.where((c >= 0) & (D <= 0), 0.0, out)
    return np.where((D > 0) & (D * fg <= c * ff), D**2 / ff, out)


def cheapest_excess(T: np.ndarray, slack: np.ndarray) -> np.ndarray:
    """The excess at which ``jerk_energy`` is least (0 if the end speed may stay, else the
    excess of the least braking jerk, slack <f, g> / ||g||^2)."""
    return np.where(slack >= 0, 0.0, slack * 3 * T / 8)


def lower_bound(
    settings: PlannerSettings,
    xi0: np.ndarray,
    goal: np.ndarray,
    T_p_min: float,
    last_rows: np.ndarray,
    reach_: Reach | None,
    front_offset: float = 0.0,
    jerk: bool = True,
    cutoff: float = math.inf,
    slack: float | None = None,
) -> float:
    """LB of the module docstring for a sequence whose last sub-region has ``last_rows``
    (local frame, unit normals, padding rows included or not), from the Eq. (3) state ``xi0``
    to ``goal``; ``front_offset`` [m] how far ahead of the front axle point the point the rows
    keep lies (the body footprint's front circle; 0 for the paper's point). inf if no plan can
    end in the set. ``reach_`` None: no reach (the bound of the range and the sub-region only).

    ``jerk`` False: the jerk term counted as 0 (E_min = 0, the bound of the reach alone; also
    at constant speed, where J_x = 0). ``cutoff``: below inf, a bound that is only sure to
    exceed ``cutoff`` whenever the exact one does (the pruning test needs no more): if the
    jerk term leaves the bound below the cutoff, the bound without it. ``slack``: the
    sub-region slack the candidate is accepted with (``candidates.slack_allowed``), by
    default ``max_region_violation``.

    On the grid of ``reach_.t``, T in [t_k, t_k+1] costs at least w_t t_k plus the goal term
    at d(t_k+1), as w_t T grows and d(T) shrinks with T."""
    s, w = settings, settings.weights
    start = np.asarray(xi0[:2], float)
    range_ = s.R_lidar * math.sqrt(1.0 + ROW_TOLERANCE)
    grow = (s.max_region_violation if slack is None else slack) + ROW_TOLERANCE
    limit = range_ + front_offset  # the rows keep the front point, the range the axle's
    polygon = terminal_polygon(np.asarray(last_rows, float), start, limit, grow)
    if len(polygon) < 3:
        return math.inf
    T_lo = max(T_p_min - ROW_TOLERANCE, 0.0)
    if reach_ is None:
        lo, radii = np.array([T_lo]), np.array([limit])
    else:
        t, r = reach_.t, reach_.distance
        lo = np.concatenate(([T_lo], t[(t > T_lo) & (t < s.T_p_max)]))
        hi = np.append(lo[1:], s.T_p_max + ROW_TOLERANCE)
        radii = np.minimum(np.interp(hi, t, r) + front_offset, limit)
    s_0 = math.sqrt(float(np.sum((start - goal) ** 2)) + GOAL_SMOOTHING**2)

    def goal_term(r: np.ndarray) -> np.ndarray:
        d = np.maximum(distances_within(polygon, goal, start, r.ravel()) - front_offset, 0.0)
        return w.w_goal * np.sqrt(d**2 + GOAL_SMOOTHING**2).reshape(r.shape) / s_0

    free = w.w_t * lo + goal_term(radii)
    w_jerk = w.w_I3 * w.w_J * JERK_SHARE
    if not jerk or reach_ is None or s.mode == "constant" or w_jerk == 0:
        return float(np.min(free))
    # With the jerk term: the bound is at most its value at the horizon that is least
    # without it, and only the horizons below that without it can hold its least.

    def with_jerk(rows: np.ndarray) -> float:
        r, energy = _excess_cells(s, xi0, lo[rows], hi[rows], radii[rows] - front_offset, w_jerk)
        total = w.w_t * lo[rows, None] + goal_term(r + front_offset) + w_jerk * energy
        return float(np.min(total))

    at_least = with_jerk(np.array([int(np.argmin(free))]))
    if at_least <= cutoff < math.inf:
        return float(np.min(free))
    rows = np.flatnonzero(free < min(at_least, cutoff))
    rest = free[free >= min(at_least, cutoff)]
    tried = with_jerk(rows) if len(rows) else math.inf
    return min(at_least, tried, float(np.min(rest)) if len(rest) else math.inf)


def _excess_cells(
    settings: PlannerSettings,
    xi0: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    cap: np.ndarray,
    w_jerk: float,
) -> tuple[np.ndarray, np.ndarray]:
    """For the horizons T in [lo, hi] (one row each) and cells of the excess D from its
    cheapest value up to where the reach ``cap`` binds or jerk costs (``w_jerk`` E) more than
    ``EXCESS_SPAN`` (the span bears on the bound's tightness only), the last cell open above
    (columns):
    the largest radius of a cell's end (at its larger D, at most ``cap``) and the least jerk
    energy in the cell (E_min falls up to the cheapest excess, then rises), at the larger
    end-speed slack of [lo, hi] and the lesser of both ends' energies."""
    U0, a0 = float(xi0[3]), float(xi0[7])
    T = np.column_stack((lo, hi))
    peak = np.clip(-U0 / a0, lo, hi) if a0 < 0 else hi
    ends = np.column_stack((T, peak))
    base = np.max(U0 * ends + a0 * ends**2 / 2, axis=1)
    slack = settings.U_threshold + ROW_TOLERANCE - U0 - a0 * (hi if a0 < 0 else lo)
    cheapest = cheapest_excess(T, slack[:, None])
    first = np.min(cheapest, axis=1)
    span = np.sqrt(EXCESS_SPAN / w_jerk * np.max(T, axis=1) ** 5 / 320)
    last = np.clip(cap / REACH_MARGIN - base, first, first + span)
    q = np.linspace(0.0, 1.0, EXCESS_CELLS + 1)
    D = first[:, None] + (last - first)[:, None] * q[None, :]
    high = np.column_stack((D[:, 1:], np.full(len(D), np.inf)))  # the open cell last
    radius = np.clip(REACH_MARGIN * (base[:, None] + high), 0.0, cap[:, None])
    least = np.clip(cheapest[:, None, :], D[..., None], high[..., None])
    energy = np.min(jerk_energy(T[:, None, :], least, slack[:, None, None]), axis=2)
    return radius, energy
