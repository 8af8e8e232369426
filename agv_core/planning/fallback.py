"""What the vehicle does when no candidate succeeds: the previous plan's rest, or braking."""

from __future__ import annotations

import numpy as np

from agv_core.planning.halfplanes import SafeRegionTest
from agv_core.planning.plan import PlanningState, Trajectory
from agv_core.planning.settings import PlannerSettings
from agv_core.planning.solution import trajectory_from_states
from agv_core.vehicle.envelope import a_x_min
from agv_core.vehicle.params import VehicleParams
from agv_core.vehicle.planning_model import rhs

U_STOPPED = 0.5  # [m/s]: below this the braking plan holds the speed instead of braking


def reusable_rest(
    previous: Trajectory | None, elapsed: float, t_exec: float, safe: SafeRegionTest
) -> Trajectory | None:
    """The previous trajectory from ``elapsed`` on, if it lasts t_exec and stays in the region."""
    if previous is None or previous.T_p < elapsed + t_exec:
        return None
    rest = previous.after(elapsed)
    return rest if bool(np.all(safe(rest.x, rest.y))) else None


def _braking_controls(xi: np.ndarray, p: VehicleParams) -> np.ndarray:
    """s_f straightens the wheel, J_x drives a_x to the envelope's a_x,min(U) (Eq. 25)."""
    U, delta_f, a_x = xi[3], xi[6], xi[7]
    a_target = a_x_min(U, p.envelope) if U > U_STOPPED else 0.0
    s_f = np.clip(-2.0 * delta_f, -p.s_max, p.s_max)
    J_x = np.clip(10.0 * (a_target - a_x), -p.J_max, p.J_max)
    return np.array([s_f, J_x])


def braking_time(state: PlanningState, p: VehicleParams, settings: PlannerSettings) -> float:
    """Time to stop from U_carry: the jerk-limited ramp to a_x,min, the braking, 1 s to spare."""
    a_min = abs(float(a_x_min(state.U_carry, p.envelope)))
    return min(settings.T_p_max, state.U_carry / a_min + a_min / p.J_max + 1.0)


def braking_trajectory(
    state: PlanningState, p: VehicleParams, duration: float, dt: float = 0.02
) -> Trajectory:
    """Full braking along the planning model (Eq. 14), world frame, RK4 at step dt.

    Starts from the Eq. (3) state (carried U, a_x, delta_f); U never drops below U_min.
    """
    xi = np.array(
        [state.x, state.y, state.psi, state.U_carry, state.V, state.r, state.delta_f_carry,
         state.a_x_carry]
    )  # fmt: skip
    n = max(int(np.ceil(duration / dt)), 1)
    out = np.empty((8, n + 1))
    out[:, 0] = xi
    for k in range(n):
        z = _braking_controls(xi, p)

        def f(x: np.ndarray, z: np.ndarray = z) -> np.ndarray:
            return rhs(x, z, p)

        k1 = f(xi)
        k2 = f(xi + dt / 2 * k1)
        k3 = f(xi + dt / 2 * k2)
        k4 = f(xi + dt * k3)
        xi = xi + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if xi[3] <= U_STOPPED:
            xi[3], xi[7] = max(xi[3], p.U_min), max(xi[7], 0.0)
        out[:, k + 1] = xi
    return trajectory_from_states(np.linspace(0.0, n * dt, n + 1), out, p)
