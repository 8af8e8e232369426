"""What the vehicle does when no candidate succeeds: the previous plan's rest, or braking.

First the rest of the previous plan if it was an OCP solution and stays in the new safe region
(the next replan may well succeed). Else a braking plan, the best of these, simulated on the
planning model (Eq. 14) and judged against the step's safe region (``room.leaving``: the
front axle point and, with the body footprint, the body circles):

1. braking along the previous plan's path (the truck keeps steering where the last good plan
   steered, e.g. through a gap);
2. braking with the wheel straightened, as hard as the rear tires allow (Eq. 23): in a turn at
   speed, braking unloads the inner rear tire and full braking can lift it off where gentler
   braking does not;
3. braking along each chain of sub-regions of the room (``room.chain_polyline``), at full and
   at ``PATH_BRAKING`` of a_x,min: the truck follows the corridor round a bend while it brakes.

Of those whose rear tires stay loaded (the straight one always counts) the one that stays in
the safe region longest is taken; of equal ones, the one that gets least far out of it, then
braking straight (the shortest stop), then the first in this order. So the first plan that
never leaves the region is taken, as before, and the corridor is followed only where both
others leave it. The region is the one the closed loop partitioned from the scan shortened to
where tracked moving obstacles may be (``sensing.tracking.predicted_scan``), so a braking plan
keeps out of their predicted sweeps as the OCP's plans do.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from functools import lru_cache

import casadi as ca
import numpy as np

from agv_core.planning.footprint import footprint_circles
from agv_core.planning.halfplanes import SafeRegionTest
from agv_core.planning.plan import Candidate, Plan, PlanningState, Trajectory
from agv_core.planning.room import BrakingRoom, chain_polyline, leaving
from agv_core.planning.settings import PlannerSettings
from agv_core.planning.solution import commands_from, trajectory_from_states
from agv_core.vehicle.envelope import a_x_min
from agv_core.vehicle.params import VehicleParams
from agv_core.vehicle.planning_model import N_CONTROL, N_STATE, rhs

U_STOPPED = 0.5  # [m/s]: a braking plan this slow comes to rest (the model is singular there)


def reusable_rest(
    previous: Trajectory | None, elapsed: float, t_exec: float, safe: SafeRegionTest
) -> Trajectory | None:
    """The previous trajectory from ``elapsed`` on, if it lasts t_exec and stays in the region."""
    if previous is None or previous.T_p < elapsed + t_exec:
        return None
    rest = previous.after(elapsed)
    return rest if bool(np.all(safe(rest.x, rest.y))) else None


STEER_GAIN = 2.0  # [1/s]: steering-angle error to steering rate, clipped to s_max
LOOKAHEAD, LOOKAHEAD_TIME = 6.0, 1.0  # [m], [s]: pure-pursuit lookahead max(6 m, 1 s U)
PATH_BRAKING = 0.6  # share of a_x,min along a path: hard braking in a turn unloads the rear
LIFT_OFF_SHARE = 0.8  # braking moves load off the rear axle: steer to 80 % of a_y,max at most
CHAIN_SHARES = (1.0, PATH_BRAKING)  # of a_x,min along a chain of sub-regions, in this order
MAX_CHAINS = 6  # chains of the room tried at most, in their order
STRAIGHT = "braking straight"


def _braking_controls(
    xi: np.ndarray, p: VehicleParams, delta_target: float, share: float
) -> np.ndarray:
    """s_f turns the wheel to ``delta_target``, J_x drives a_x to ``share`` of a_x,min(U)
    (Eq. 7, 25)."""
    U, delta_f, a_x = xi[3], xi[6], xi[7]
    a_target = share * a_x_min(U, p.envelope) if U > U_STOPPED else 0.0
    s_f = np.clip(STEER_GAIN * (delta_target - delta_f), -p.s_max, p.s_max)
    J_x = np.clip(10.0 * (a_target - a_x), -p.J_max, p.J_max)
    return np.array([s_f, J_x])


def braking_time(
    state: PlanningState, p: VehicleParams, settings: PlannerSettings, share: float = 1.0
) -> float:
    """Time to stop from U_carry braking at ``share`` of a_x,min: the jerk-limited ramp, the
    braking, 1 s to spare; at most T_p,max (all of it when the share is 0)."""
    a_min = share * abs(float(a_x_min(state.U_carry, p.envelope)))
    if a_min <= 0.0:
        return settings.T_p_max
    return min(settings.T_p_max, state.U_carry / a_min + a_min / p.J_max + 1.0)


def _distance(points: np.ndarray) -> np.ndarray:
    """Distance along the polyline of (n, 2) ``points`` at each point."""
    step = np.hypot(*np.diff(points, axis=0).T)
    return np.concatenate(([0.0], np.cumsum(step)))


def _pursuit(xi: np.ndarray, along: tuple, travelled: float, p: VehicleParams) -> float:
    """Pure-pursuit steering angle towards the path point LOOKAHEAD m beyond ``travelled``,
    within the kinematic angle of LIFT_OFF_SHARE of the lift-off lateral acceleration."""
    s, x, y = along
    ahead = travelled + max(LOOKAHEAD, LOOKAHEAD_TIME * xi[3])
    tx, ty = np.interp(ahead, s, x), np.interp(ahead, s, y)
    alpha = np.arctan2(ty - xi[1], tx - xi[0]) - xi[2]
    alpha = np.arctan2(np.sin(alpha), np.cos(alpha))
    distance = max(np.hypot(tx - xi[0], ty - xi[1]), 1e-3)
    U = max(float(xi[3]), 0.1)
    limit = min(p.delta_max, float(np.arctan(p.wheelbase * LIFT_OFF_SHARE * p.a_y_max / U**2)))
    wanted = np.arctan(2.0 * p.wheelbase * np.sin(alpha) / distance)
    return float(np.clip(wanted, -limit, limit))


@lru_cache(maxsize=8)
def _rk4_step(p: VehicleParams, dt: float) -> ca.Function:
    """One classical Runge-Kutta step of the planning model (Eq. 14), controls held, as one
    CasADi SX function: a Python loop over numpy right-hand sides took about 0.1 s per
    braking plan, a tenth of it this way."""
    xi, z = ca.SX.sym("xi", N_STATE), ca.SX.sym("z", N_CONTROL)
    k1 = rhs(xi, z, p)
    k2 = rhs(xi + dt / 2 * k1, z, p)
    k3 = rhs(xi + dt / 2 * k2, z, p)
    k4 = rhs(xi + dt * k3, z, p)
    return ca.Function("rk4", [xi, z], [xi + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])


def braking_trajectory(
    state: PlanningState,
    p: VehicleParams,
    duration: float,
    dt: float = 0.02,
    path: np.ndarray | None = None,
    share: float | None = None,
) -> Trajectory:
    """Braking at ``share`` of a_x,min along the planning model (Eq. 14), world frame, RK4 at
    step dt.

    Starts from the Eq. (3) state (carried U, a_x, delta_f). Once U is down to U_STOPPED the
    truck is at rest: the plan stays where it is at U_min (the driver brakes to a stop). With a
    ``path`` ((n, 2) world points: the previous plan's rest, a chain's polyline) the wheel
    steers after it by pure pursuit, so the truck brakes along that path; without one, or past
    its end, the wheel straightens. The share is 1 (full braking) by default, PATH_BRAKING
    along a path.
    """
    if share is None:
        share = 1.0 if path is None else PATH_BRAKING
    along = None if path is None else (_distance(path), path[:, 0], path[:, 1])
    travelled = 0.0
    xi = np.array(
        [
            state.x,
            state.y,
            state.psi,
            state.U_carry,
            state.V,
            state.r,
            state.delta_f_carry,
            state.a_x_carry,
        ]
    )
    n = max(int(np.ceil(duration / dt)), 1)
    step = _rk4_step(p, dt)
    out = np.empty((8, n + 1))
    out[:, 0] = _at_rest(xi, p) if xi[3] <= 0.0 else xi  # Eq. (14) divides by U
    for k in range(n):
        if xi[3] <= U_STOPPED:  # at rest from here: not integrated (singular at standstill)
            xi = _at_rest(xi, p)
            out[:, k + 1] = xi
            continue
        delta_target = 0.0
        if along is not None and travelled <= along[0][-1]:
            delta_target = _pursuit(xi, along, travelled, p)
        z = _braking_controls(xi, p, delta_target, share)
        xi = np.asarray(step(xi, z), dtype=float).ravel()
        travelled += float(np.hypot(xi[0] - out[0, k], xi[1] - out[1, k]))
        out[:, k + 1] = xi
    return trajectory_from_states(np.linspace(0.0, n * dt, n + 1), out, p)


def _at_rest(xi: np.ndarray, p: VehicleParams) -> np.ndarray:
    """The state ``xi`` standing still: U at U_min, no lateral speed, yaw rate or a_x."""
    rest = xi.copy()
    rest[3], rest[4], rest[5], rest[7] = p.U_min, 0.0, 0.0, 0.0
    return rest


BRAKING_SHARES = (1.0, 0.75, 0.5, 0.25, 0.0)  # of a_x,min, tried in turn by straight_braking


def rear_load(trajectory: Trajectory) -> float:
    """The smallest rear tire load along a trajectory [N] (Eq. 17-18)."""
    return float(min(trajectory.F_zrl.min(), trajectory.F_zrr.min()))


def straight_braking(
    state: PlanningState, p: VehicleParams, settings: PlannerSettings
) -> Trajectory:
    """Braking with the wheel straightened, at the largest of ``BRAKING_SHARES`` of a_x,min
    that keeps both rear tires at F_z,threshold or more (Eq. 23) on the planning model; if no
    share does, the one that leaves them the most load (at worst coasting: the next replan
    brakes harder once the turn has eased)."""
    tried = []
    for share in BRAKING_SHARES:
        duration = braking_time(state, p, settings, share)
        trajectory = braking_trajectory(state, p, duration, share=share)
        if rear_load(trajectory) >= p.F_z_threshold:
            return trajectory
        tried.append(trajectory)
    return max(tried, key=rear_load)  # the first of the most loaded


def _loaded(trajectory: Trajectory, p: VehicleParams) -> bool:
    return rear_load(trajectory) >= p.F_z_threshold


def braking_options(
    previous: Plan | None,
    state: PlanningState,
    elapsed: float,
    room: BrakingRoom,
    goal: tuple[float, float],
    p: VehicleParams,
    settings: PlannerSettings,
) -> Iterator[tuple[str, Trajectory]]:
    """The braking plans of the module docstring, in its order, each with what it does; of
    the ones that steer after a path, only those whose rear tires stay loaded (Eq. 23). Made
    one by one as asked for (a chain's polyline that another chain gave already is skipped)."""
    if previous is not None and previous.trajectory.T_p > elapsed:
        rest = previous.trajectory.after(elapsed)
        duration = braking_time(state, p, settings, PATH_BRAKING)
        along = braking_trajectory(state, p, duration, path=np.column_stack((rest.x, rest.y)))
        if _loaded(along, p):
            yield "braking along the previous plan's path", along
    yield STRAIGHT, straight_braking(state, p, settings)
    seen: list[np.ndarray] = []
    for k, chain in enumerate(room.chains[:MAX_CHAINS]):
        path = chain_polyline(chain, (state.x, state.y), state.psi, goal, settings.R_lidar)
        if any(np.array_equal(path, other) for other in seen):
            continue
        seen.append(path)
        for share in CHAIN_SHARES:
            duration = braking_time(state, p, settings, share)
            along = braking_trajectory(state, p, duration, path=path, share=share)
            if _loaded(along, p):
                yield f"braking along chain {k} of the safe region", along


def fallback_plan(
    candidates: tuple[Candidate, ...],
    previous: Plan | None,
    state: PlanningState,
    elapsed: float,
    safe: SafeRegionTest,
    p: VehicleParams,
    settings: PlannerSettings,
    room: BrakingRoom | None = None,
    goal: tuple[float, float] | None = None,
) -> Plan:
    """The plan when no candidate succeeded, ``elapsed`` seconds after the ``previous`` one:
    its rest if it stays in ``safe``, else the braking option (``braking_options``) that stays
    longest in ``room`` (default: the region ``safe`` alone, no chain); of equal ones the one
    that gets least far out (``room.leaving``), then braking straight (the shortest stop),
    then the first. The first that never leaves it is taken at once (the options after it
    are not made).

    ``goal`` is where the chains' polylines end nearest (default: straight ahead).
    """
    t_exec = settings.t_exec
    if previous is not None and not previous.is_fallback:
        rest = reusable_rest(previous.trajectory, elapsed, t_exec, safe)
        if rest is not None:
            reason = "no candidate succeeded: reusing the rest of the previous plan"
            return _fallback(candidates, rest, t_exec, reason)
    if goal is None:
        reach = 2.0 * settings.R_lidar
        goal = (state.x + reach * np.cos(state.psi), state.y + reach * np.sin(state.psi))
    circles = footprint_circles(settings, p)
    offsets = circles.offsets if circles is not None else ()
    best: tuple[tuple[float, float, bool], str, Trajectory] | None = None
    for what, trajectory in braking_options(
        previous, state, elapsed, room or BrakingRoom(()), goal, p, settings
    ):
        if room is None:
            leaves = (_exit_time_in(safe, trajectory), 0.0)
        else:
            leaves = leaving(trajectory, room, offsets)
        score = (leaves[0], -leaves[1], what == STRAIGHT)
        if best is None or score > best[0]:
            best = (score, what, trajectory)
        if math.isinf(leaves[0]):
            break
    (leaves_at, _, _), what, trajectory = best
    reason = f"no candidate succeeded: {what}"
    if not math.isinf(leaves_at):
        reason += f" (out of the safe region at {leaves_at:.2f} s)"
    return _fallback(candidates, trajectory, t_exec, reason)


def _exit_time_in(safe: SafeRegionTest, trajectory: Trajectory) -> float:
    """When the front axle point first leaves the region ``safe`` (+inf if it never does)."""
    out = np.flatnonzero(~np.asarray(safe(trajectory.x, trajectory.y), dtype=bool))
    return float(trajectory.t[out[0]]) if len(out) else math.inf


def _fallback(
    candidates: tuple[Candidate, ...], trajectory: Trajectory, t_exec: float, reason: str
) -> Plan:
    return Plan(
        candidates=candidates,
        chosen=None,
        trajectory=trajectory,
        commands=commands_from(trajectory, t_exec),
        is_fallback=True,
        reason=reason,
    )
