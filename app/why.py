"""Why a candidate costs what it costs: its cost J split into the terms of paper Eq. (26)-(31).

``cost_terms`` evaluates each weighted term of J at a solved candidate's collocation nodes, the
same points and quadrature the OCP sums (``agv_core.planning.ocp``): the terminal terms of
Eq. (26)-(28), the integrals I1, I2, I3 of Eq. (29)-(31) by the LGR quadrature of each phase,
and the L1 penalty on the sub-region slacks (not in the paper). Their sum is the J that IPOPT
reported for the candidate, to rounding (``tests/app/test_why.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agv_core.planning.ocp import (
    AT_GOAL,
    GOAL_SMOOTHING,
    IDELTA,
    IPSI,
    IX,
    IY,
    PSI_FADE_DISTANCE,
)
from agv_core.planning.plan import Candidate, Goal
from agv_core.planning.settings import Weights
from agv_core.planning.solution import CollocatedSolution
from agv_core.vehicle.params import VehicleParams
from agv_core.vehicle.planning_model import loads


@dataclass(frozen=True)
class CostTerm:
    """One weighted term of J: what it weighs, where the paper defines it, its value."""

    name: str
    equation: str
    value: float


@dataclass(frozen=True)
class CandidateCost:
    """A candidate's cost terms (None: it has no solution to evaluate)."""

    terms: tuple[CostTerm, ...] | None

    @property
    def total(self) -> float:
        return float(sum(t.value for t in self.terms)) if self.terms else float("nan")


def terminal_terms(
    solution: CollocatedSolution, goal: np.ndarray, w: Weights
) -> tuple[float, float, float]:
    """w_goal s_T/s_0, w_psi psi_fade psi_diff^2 and w_t T_p (Eq. 26-28); ``goal`` in the
    solution's local frame. s is smoothed over GOAL_SMOOTHING and psi_diff faded out near the
    goal, as the OCP does."""
    X = solution.nodes.X
    start, end = X[[IX, IY], 0], X[:, -1]
    s_0 = np.sqrt(np.sum((start - goal) ** 2) + GOAL_SMOOTHING**2)
    d2_T = float(np.sum((end[[IX, IY]] - goal) ** 2))
    s_T = np.sqrt(d2_T + GOAL_SMOOTHING**2)
    to_goal = goal - end[[IX, IY]]
    psi_frg = 0.0 if d2_T < AT_GOAL**2 else np.arctan2(to_goal[1], to_goal[0])
    psi_diff = np.arctan2(np.sin(end[IPSI] - psi_frg), np.cos(end[IPSI] - psi_frg))
    psi_fade = d2_T / (d2_T + PSI_FADE_DISTANCE**2)
    return (
        float(w.w_goal * s_T / s_0),
        float(w.w_psi * psi_fade * psi_diff**2),
        float(w.w_t * solution.T_p),
    )


def integrands(
    solution: CollocatedSolution, goal: np.ndarray, phi_g: float, w: Weights, v: VehicleParams
) -> dict[str, np.ndarray]:
    """I1 (Eq. 29), I2 (Eq. 30) and the three parts of I3 (Eq. 31, inner weights applied) at
    every collocation point (the nodes but the last), unweighted by w_I1, w_I2, w_I3."""
    X, Z = solution.nodes.X[:, :-1], solution.nodes.Z
    F = loads(X, v)
    I1 = 2 + np.tanh(-(F.F_zrl - w.a) / w.b) + np.tanh(-(F.F_zrr - w.a) / w.b)
    I2 = (np.sin(phi_g) * (X[IX] - goal[0]) - np.cos(phi_g) * (X[IY] - goal[1])) ** 2
    return {
        "I1": np.asarray(I1, float),
        "I2": np.asarray(I2, float),
        "steer": w.w_delta * X[IDELTA] ** 2,
        "steer rate": w.w_s * Z[0] ** 2,
        "jerk": w.w_J * Z[1] ** 2,
    }


def quadrature(solution: CollocatedSolution, values: np.ndarray) -> float:
    """The integral over the horizon of values at the collocation points: per phase,
    (T_i - T_{i-1}) / 2 times the LGR sum (Eq. 29-31 as the OCP integrates them)."""
    n_col = solution.shape.n_col
    total = 0.0
    for i, duration in enumerate(solution.nodes.durations):
        total += duration / 2 * float(solution.mesh.w @ values[i * n_col : (i + 1) * n_col])
    return float(total)


def cost_terms(
    solution: CollocatedSolution, goal: Goal, w: Weights, vehicle: VehicleParams
) -> tuple[CostTerm, ...]:
    """Every weighted term of J for a solved candidate.

    ``goal`` is the goal the planner aimed at when it solved it, in world coordinates: the
    closed loop's ``Simulation.goal``, one LIDAR range beyond the scenario's target (with the
    target's own approach direction phi_g)."""
    local = np.array([goal.x - solution.origin[0], goal.y - solution.origin[1]])
    to_goal, heading, horizon = terminal_terms(solution, local, w)
    parts = {
        k: quadrature(solution, f)
        for k, f in integrands(solution, local, goal.phi_g, w, vehicle).items()
    }
    return (
        CostTerm("goal distance w_goal s_T/s_0", "Eq. (26), (27)", to_goal),
        CostTerm("heading w_psi psi_diff^2", "Eq. (26), (28)", heading),
        CostTerm("horizon w_t T_p", "Eq. (26)", horizon),
        CostTerm("lift-off w_I1 I1", "Eq. (29)", w.w_I1 * parts["I1"]),
        CostTerm("approach line w_I2 I2", "Eq. (30)", w.w_I2 * parts["I2"]),
        CostTerm("steer w_I3 w_delta delta_f^2", "Eq. (31)", w.w_I3 * parts["steer"]),
        CostTerm("steer rate w_I3 w_s s_f^2", "Eq. (31)", w.w_I3 * parts["steer rate"]),
        CostTerm("jerk w_I3 w_J J_x^2", "Eq. (31)", w.w_I3 * parts["jerk"]),
        CostTerm(
            "sub-region slack w_slack",
            "not in the paper",
            w.w_slack * float(np.sum(solution.nodes.slack)),
        ),
    )


def candidate_cost(
    candidate: Candidate, goal: Goal, w: Weights, vehicle: VehicleParams
) -> CandidateCost:
    """The cost terms of a candidate that has a solution; none for one that has not."""
    solution = candidate.solution
    if not isinstance(solution, CollocatedSolution):
        return CandidateCost(None)
    return CandidateCost(cost_terms(solution, goal, w, vehicle))
