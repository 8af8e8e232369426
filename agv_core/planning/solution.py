"""A solved OCP as continuous functions of time: the collocation polynomials of every phase."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from agv_core.planning.collocation import HPMesh
from agv_core.planning.ocp import IPSI, IU, IV, IX, IY, NodeSolution, OCPShape
from agv_core.planning.plan import Commands, Trajectory
from agv_core.vehicle.params import VehicleParams
from agv_core.vehicle.planning_model import LowSpeedBlend, loads, low_speed_blend


@dataclass(frozen=True)
class CollocatedSolution:
    """Node values of one solve (local frame), the frame origin, and IPOPT's multipliers."""

    shape: OCPShape
    mesh: HPMesh = field(repr=False)
    nodes: NodeSolution = field(repr=False)
    origin: tuple[float, float]
    lam_x: np.ndarray = field(repr=False)
    lam_g: np.ndarray = field(repr=False)

    @property
    def T_p(self) -> float:
        return self.nodes.T_p

    def _phase_of(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Phase index and phase-local tau in [-1, 1] of each time."""
        ends = self.nodes.phase_ends
        starts = ends - self.nodes.durations
        t = np.clip(t, 0.0, ends[-1])
        phase = np.clip(np.searchsorted(ends, t, side="left"), 0, self.shape.n_phases - 1)
        tau = 2.0 * (t - starts[phase]) / self.nodes.durations[phase] - 1.0
        return phase, tau

    def states(self, t: np.ndarray, world: bool = True) -> np.ndarray:
        """(8, len(t)) states from the phase polynomials (Eq. 14's state order)."""
        t = np.atleast_1d(np.asarray(t, float))
        phase, tau = self._phase_of(t)
        out = np.empty((self.nodes.X.shape[0], len(t)))
        n_col = self.shape.n_col
        for i in np.unique(phase):
            pick = phase == i
            values = self.nodes.X[:, i * n_col : (i + 1) * n_col + 1]
            out[:, pick] = self.mesh.interpolate(values, tau[pick])
        if world:
            out[IX] += self.origin[0]
            out[IY] += self.origin[1]
        return out

    def extended_states(self, t: np.ndarray) -> np.ndarray:
        """World-frame states; past T_p the truck goes straight on at its final speed.

        For initial guesses only: beyond the horizon V, r, delta_f and a_x are zero.
        """
        t = np.atleast_1d(np.asarray(t, float))
        out = self.states(np.minimum(t, self.T_p))
        late = t > self.T_p
        if np.any(late):
            end = out[:, -1] if not late[-1] else self.states(np.array([self.T_p]))[:, 0]
            run = (t[late] - self.T_p) * end[IU]
            out[:, late] = end[:, None]
            out[IX, late] += run * np.cos(end[IPSI])
            out[IY, late] += run * np.sin(end[IPSI])
            out[IV:, late] = 0.0
        return out

    def controls(self, t: np.ndarray) -> np.ndarray:
        """(2, len(t)) controls s_f, J_x, piecewise linear between collocation points."""
        t_nodes = self.node_times()[:-1]
        return np.vstack([np.interp(t, t_nodes, z) for z in self.nodes.Z])

    def node_times(self) -> np.ndarray:
        d = self.nodes.durations
        starts = np.concatenate(([0.0], np.cumsum(d)[:-1]))
        local = (self.mesh.tau[:-1] + 1.0) / 2.0
        t = [starts[i] + d[i] * local for i in range(self.shape.n_phases)]
        return np.concatenate((*t, [self.T_p]))


def sample(solution: CollocatedSolution, vehicle: VehicleParams, n: int) -> Trajectory:
    """The trajectory at n uniform times over [0, T_p], with its rear tire loads (Eq. 17-21) on
    the planning model its OCP was solved with (the shape's ``low_speed``)."""
    t = np.linspace(0.0, solution.T_p, n)
    blend = low_speed_blend(solution.shape.low_speed)
    return trajectory_from_states(t, solution.states(t), vehicle, blend)


def trajectory_from_states(
    t: np.ndarray, X: np.ndarray, vehicle: VehicleParams, blend: LowSpeedBlend | None = None
) -> Trajectory:
    F = loads(X, vehicle, blend)
    return Trajectory(
        t, X[0], X[1], X[2], X[3], X[4], X[5], X[6], X[7],
        np.asarray(F.F_zrl, float), np.asarray(F.F_zrr, float),
    )  # fmt: skip


def commands_from(trajectory: Trajectory, t_exec: float, n: int = 26) -> Commands:
    """delta_f, U and a_x over [0, t_exec] from a sampled trajectory."""
    t = np.linspace(0.0, t_exec, n)
    return Commands(t, trajectory.at(t, "delta_f"), trajectory.at(t, "U"), trajectory.at(t, "a_x"))


def exact_commands(solution: CollocatedSolution, t_exec: float, n: int = 26) -> Commands:
    """delta_f, U and a_x over [0, t_exec] from the collocation polynomials."""
    t = np.linspace(0.0, t_exec, n)
    X = solution.states(t, world=False)
    return Commands(t, X[6], X[3], X[7])
