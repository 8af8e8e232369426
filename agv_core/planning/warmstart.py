"""Initial guesses: the previous solution shifted by the executed time, or a cold straight run."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy.optimize import linprog

from agv_core.planning.ocp import IAX, IDELTA, IPSI, IR, IU, IV, IX, IY, MultiPhaseOCP, NodeSolution
from agv_core.planning.settings import PlannerSettings
from agv_core.planning.solution import CollocatedSolution
from agv_core.vehicle.planning_model import blend_weight

MIN_PHASE = 0.01  # [s]: shortest phase in a guess (as PlannerSettings.T_phase_min)
BLEND_TIME = 1.0  # [s]: decay of the start mismatch blended into a previous solution


def node_violation(rows: np.ndarray, X: np.ndarray, shape_n_col: int) -> np.ndarray:
    """Sub-region violation [m] (>= 0) of every node but the first, phase rows ``rows``."""
    n_phases = rows.shape[0]
    out = np.zeros(X.shape[1] - 1)
    for i in range(n_phases):
        nodes = np.arange(i * shape_n_col, (i + 1) * shape_n_col + 1)
        nodes = nodes[nodes > 0]
        d = rows[i, :, 0:1] * X[IX, nodes] + rows[i, :, 1:2] * X[IY, nodes] - rows[i, :, 2:3]
        out[nodes - 1] = np.maximum(out[nodes - 1], d.max(axis=0))
    return np.maximum(out, 0.0)


def _shifted_boundaries(ends: np.ndarray, dt: float, min_phase: float) -> np.ndarray:
    """Old-time phase boundaries of the shifted guess: start at dt, each phase >= min_phase,
    the last phase extended by dt so the horizon keeps its length."""
    bounds = [dt]
    for end in ends:
        bounds.append(max(end, bounds[-1] + min_phase))
    bounds[-1] += dt
    return np.array(bounds)


def _in_frame(
    X: np.ndarray, t: np.ndarray, origin: tuple[float, float], xi0: np.ndarray
) -> np.ndarray:
    """World states at node times t moved into the new frame and onto the new initial state.

    The mismatch between the old trajectory's start and xi0 (a losing candidate branches off
    where the truck did not go) is blended out as exp(-t / BLEND_TIME): a jump at the first,
    closely spaced LGR nodes would start IPOPT far from feasibility.
    """
    X[IX] -= origin[0]
    X[IY] -= origin[1]
    X += (np.asarray(xi0, float) - X[:, 0])[:, None] * np.exp(-t / BLEND_TIME)[None, :]
    X[:, 0] = xi0
    return X


def shifted_guess(
    previous: CollocatedSolution,
    ocp: MultiPhaseOCP,
    xi0: np.ndarray,
    rows: np.ndarray,
    origin: tuple[float, float],
    dt: float,
    min_phase: float = MIN_PHASE,
) -> NodeSolution:
    """The previous solution from dt on, re-collocated on the new nodes, in the new frame.

    Phase boundaries keep their old times (a phase nearly done keeps ``min_phase``); the last
    phase runs dt past the old horizon, straight on (``extended_states``).
    """
    b = _shifted_boundaries(previous.nodes.phase_ends, dt, min_phase)
    return _recollocated(previous, ocp, np.diff(b), xi0, rows, origin, dt)


def _recollocated(
    previous: CollocatedSolution,
    ocp: MultiPhaseOCP,
    durations: np.ndarray,
    xi0: np.ndarray,
    rows: np.ndarray,
    origin: tuple[float, float],
    dt: float,
) -> NodeSolution:
    """The previous solution from dt on at the nodes of phases of these ``durations``, moved
    into the new frame and onto xi0 (``_in_frame``), with its controls."""
    t_old = ocp.node_times(durations) + dt
    X = _in_frame(previous.extended_states(t_old), t_old - dt, origin, xi0)
    Z = previous.controls(np.minimum(t_old[:-1], previous.T_p))
    return NodeSolution(X, Z, durations, node_violation(rows, X, ocp.shape.n_col))


def max_violation(guess: NodeSolution) -> float:
    """How far a guess leaves the new sub-regions: the largest node violation [m]."""
    return float(np.max(guess.slack, initial=0.0))


def inner_point(rows: np.ndarray, near: np.ndarray, r_max: float) -> np.ndarray | None:
    """A point of {A x + B y <= C} as deep inside as possible (up to r_max), then near ``near``.

    LP over (x, y, r, u, v): maximise r - 1e-3 (u + v) with u, v >= |(x, y) - near| and every
    row pushed in by r. None if the set is empty.
    """
    real = np.hypot(rows[:, 0], rows[:, 1]) > 0.5
    rows = rows[real]
    n = len(rows)
    A_ub = np.zeros((n + 4, 5))
    A_ub[:n, 0], A_ub[:n, 1], A_ub[:n, 2] = rows[:, 0], rows[:, 1], 1.0
    b_ub = np.concatenate((rows[:, 2], [near[0], -near[0], near[1], -near[1]]))
    A_ub[n:, :2] = [[1, 0], [-1, 0], [0, 1], [0, -1]]
    A_ub[n : n + 2, 3] = -1.0
    A_ub[n + 2 :, 4] = -1.0
    res = linprog(
        c=[0.0, 0.0, -1.0, 1e-3, 1e-3],
        A_ub=A_ub,
        b_ub=b_ub,
        bounds=[(None, None), (None, None), (0.0, r_max), (0.0, None), (0.0, None)],
        method="highs",
    )
    return res.x[:2] if res.status == 0 else None


def _disc(centre: np.ndarray, radius: float, sides: int = 8) -> np.ndarray:
    """Rows of a regular polygon inscribed in the disc (a stand-in for the range, Eq. 12)."""
    phi = 2 * np.pi * np.arange(sides) / sides
    h = radius * np.cos(np.pi / sides)
    normals = np.column_stack((np.cos(phi), np.sin(phi)))
    return np.column_stack((normals, normals @ centre + h))


def waypoints(
    rows: np.ndarray, start: np.ndarray, heading: float, goal: np.ndarray, reach: float
) -> np.ndarray:
    """Start, a point in each consecutive sub-region intersection, and the point of the last
    sub-region nearest the goal, all within ``reach`` of the start when possible.

    Switch i aims at the point (i + 1) reach / N straight ahead (N phases): sub-regions fanning
    out from the sensor meet only along a ray, and the ray's point nearest the truck (the apex)
    would make the guess turn on the spot. Fewer points come back when an intersection is empty.
    """
    points = [np.asarray(start, float)]
    ahead = np.array([np.cos(heading), np.sin(heading)])
    disc = _disc(points[0], reach)
    n = rows.shape[0]
    for i in range(n - 1):
        target = points[0] + (i + 1) * reach / n * ahead
        both = np.vstack((rows[i], rows[i + 1]))
        p = inner_point(np.vstack((both, disc)), target, 5.0)
        p = inner_point(both, target, 5.0) if p is None else p
        if p is None:
            return np.array(points)
        points.append(p)
    last = inner_point(np.vstack((rows[-1], disc)), goal, 0.0)
    last = inner_point(rows[-1], goal, 0.0) if last is None else last
    if last is not None and np.linalg.norm(last - points[-1]) > 1.0:
        points.append(last)
    return np.array(points)


def _along(pts: np.ndarray, t_pts: np.ndarray, t: np.ndarray, psi0: float) -> tuple:
    """Position, heading and yaw rate at times t on the polyline pts reached at times t_pts.

    The heading runs linearly between the segments' mid-times (from psi0 at t = 0), so the
    yaw rate is finite at the corners.
    """
    x, y = np.interp(t, t_pts, pts[:, 0]), np.interp(t, t_pts, pts[:, 1])
    seg = np.arctan2(np.diff(pts[:, 1]), np.diff(pts[:, 0]))
    seg = psi0 + np.unwrap(np.concatenate(([0.0], seg - psi0)))[1:]
    t_key = np.concatenate(([0.0], 0.5 * (t_pts[:-1] + t_pts[1:]), [t_pts[-1]]))
    psi_key = np.concatenate(([psi0], seg, [seg[-1]]))
    psi = np.interp(t, t_key, psi_key)
    rate = np.diff(psi_key) / np.maximum(np.diff(t_key), 1e-6)
    k = np.clip(np.searchsorted(t_key, t, side="right") - 1, 0, len(rate) - 1)
    return x, y, psi, rate[k]


def polyline_guess(
    ocp: MultiPhaseOCP, xi0: np.ndarray, rows: np.ndarray, goal: np.ndarray, reach: float
) -> NodeSolution:
    """Cold guess along straight segments through ``waypoints`` at the initial speed.

    With one waypoint per phase switch, phase i ends at the i-th one (segments between
    waypoints lie in the shared sub-region, so the guess keeps every phase in its region);
    otherwise the phases split the path evenly. Heading follows the segments, yaw rate and
    steering are the kinematic ones; V is 0, or from a start below U_high with the low-speed
    blend the bicycle's L_r r in the blend's share (a plan from 2 m/s into an S-bend hit its
    cap from V = 0 and converged from this, docs/planner.md, "Walking speed").
    """
    s = ocp.shape
    p0 = xi0[[IX, IY]]
    pts = waypoints(rows, p0, xi0[IPSI], goal, reach)
    if len(pts) < 2:
        ahead = p0 + reach * np.array([np.cos(xi0[IPSI]), np.sin(xi0[IPSI])])
        pts = np.vstack((p0, ahead))
    U0 = max(xi0[IU], 1.0)
    t_pts = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1) / U0)))
    if len(pts) == s.n_phases + 1:
        durations = np.maximum(np.diff(t_pts), 0.3)
        t_pts = np.concatenate(([0.0], np.cumsum(durations)))
    else:
        durations = np.full(s.n_phases, max(t_pts[-1], 1.0) / s.n_phases)
    t = ocp.node_times(durations)
    X = np.repeat(np.asarray(xi0, float)[:, None], s.n_nodes, axis=1)
    X[IX], X[IY], X[IPSI], r = _along(pts, t_pts, t, xi0[IPSI])
    p = ocp.vehicle
    r_max = p.a_y_max / U0
    X[IR] = np.clip(r, -r_max, r_max)
    X[IV], X[IAX] = 0.0, 0.0
    if ocp.blend is not None and xi0[IU] < ocp.blend.U_high:  # the bicycle's V = L_r r,
        X[IV] = (1.0 - blend_weight(xi0[IU], ocp.blend)) * p.L_r * X[IR]  # in its share
    X[IDELTA] = np.clip(p.wheelbase * X[IR] / U0, -p.delta_max, p.delta_max)
    X[IU] = xi0[IU]
    X[:, 0] = xi0
    Z = np.zeros((2, s.n_phases * s.n_col))
    return NodeSolution(X, Z, durations, node_violation(rows, X, s.n_col))


def rephased_guess(
    previous: CollocatedSolution,
    ocp: MultiPhaseOCP,
    xi0: np.ndarray,
    rows: np.ndarray,
    origin: tuple[float, float],
    dt: float,
    min_horizon: float = 0.0,
    extension: float = 3.0,
) -> NodeSolution | None:
    """The previous trajectory from dt on (run straight on for up to ``extension`` past its
    end), cut into the new phases where it first enters each next sub-region and ended where
    it first leaves the last one; None if it never enters one, or if it leaves the last one
    before ``min_horizon`` (the step's horizon floor, Eq. 13: a guess that starts outside its
    last sub-region would collapse to a 0.01 s horizon). (Sub-regions fanning out from the
    sensor meet only along a ray, which a sampled trajectory crosses but never hits.)
    """
    s = ocp.shape
    t_old = np.linspace(dt, previous.T_p + extension, 240)
    X = previous.extended_states(t_old)
    x, y = X[IX] - origin[0], X[IY] - origin[1]
    bounds, k = [0.0], 0
    for i in range(s.n_phases - 1):
        hits = np.flatnonzero(_distance(rows[i + 1], x[k:], y[k:]) <= 0.0)
        if len(hits) == 0:
            return None
        k += int(hits[0])
        bounds.append(max(t_old[k] - dt, bounds[-1] + MIN_PHASE))
    inside_last = _distance(rows[-1], x[k:], y[k:]) <= 0.0
    stay = int(np.argmin(inside_last)) if not inside_last.all() else len(inside_last)
    bounds.append(max(t_old[k + max(stay - 1, 0)] - dt, bounds[-1] + MIN_PHASE))
    if bounds[-1] < min_horizon:
        return None
    return _recollocated(previous, ocp, np.diff(bounds), xi0, rows, origin, dt)


def _distance(rows: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return (rows[:, 0:1] * x + rows[:, 1:2] * y - rows[:, 2:3]).max(axis=0)


class Guess(NamedTuple):
    """An initial guess, its kind ("shifted", "rephased", "polyline") and where it came from."""

    nodes: NodeSolution
    kind: str
    source: CollocatedSolution | None


def cold_guess(
    ocp: MultiPhaseOCP, xi0: np.ndarray, rows: np.ndarray, goal: np.ndarray, s: PlannerSettings
) -> Guess:
    """The polyline guess through the sub-region intersections, within 0.9 R_lidar."""
    return Guess(polyline_guess(ocp, xi0, rows, goal, 0.9 * s.R_lidar), "polyline", None)


def best_guess(
    memory: list[CollocatedSolution],
    age: float,
    ocp: MultiPhaseOCP,
    xi0: np.ndarray,
    rows: np.ndarray,
    origin: tuple[float, float],
    goal: np.ndarray,
    s: PlannerSettings,
    min_horizon: float = 0.0,
) -> Guess:
    """The initial guess for one OCP from the previous step's solutions (``age`` s old).

    In order of preference, the best-fitting one that leaves the new sub-regions by at most
    ``guess_tolerance``: a solution of this shape shifted by ``age``, a solution of any shape
    re-cut into the new phases that stays in them for ``min_horizon``, else the cold polyline
    guess.
    """
    usable = [m for m in memory if m.T_p > age + s.t_exec]
    best: tuple[float, Guess] | None = None
    for previous in (m for m in usable if m.shape == ocp.shape):
        nodes = shifted_guess(previous, ocp, xi0, rows, origin, age)
        fit = max_violation(nodes)
        if fit <= s.guess_tolerance and (best is None or fit < best[0]):
            best = (fit, Guess(nodes, "shifted", previous))
    if best is None:
        for previous in usable:
            nodes = rephased_guess(previous, ocp, xi0, rows, origin, age, min_horizon)
            fit = math.inf if nodes is None else max_violation(nodes)
            if fit <= s.guess_tolerance and (best is None or fit < best[0]):
                best = (fit, Guess(nodes, "rephased", previous))
    return cold_guess(ocp, xi0, rows, goal, s) if best is None else best[1]
