"""Values that cross the planner's boundary: state in, candidates and the chosen plan out."""

from __future__ import annotations

import math
from dataclasses import KW_ONLY, dataclass, field

import numpy as np

PRUNED = "Pruned_Lower_Bound"  # not solved: its bound on J is above a usable candidate's J
TRAJECTORY_FIELDS = ("x", "y", "psi", "U", "V", "r", "delta_f", "a_x")


@dataclass(frozen=True)
class Goal:
    """The target [m] (world), the direction it is to be passed in and the reach radius.

    ``approach_deg`` is the approach direction phi_g of paper Eq. (30) in degrees, as scenario
    files write it (``phi_g`` is the same in radians); ``tolerance`` [m] is how close a run
    must come to the target to have reached it (the simulation's test, not the planner's).
    Both are keyword-only, so an angle in radians cannot pass for one in degrees.
    """

    x: float
    y: float
    _: KW_ONLY
    approach_deg: float = 90.0
    tolerance: float = 5.0

    @property
    def phi_g(self) -> float:
        return math.radians(self.approach_deg)


@dataclass(frozen=True)
class PlanningState:
    """The OCP's initial state, paper Eq. (3).

    x, y (front axle centre, world), psi, V and r are measured. U, a_x and delta_f are the values
    the previous plan had at the end of its executed part (``U_carry`` ...), so the reference speed
    and the steering stay smooth; on the first step they are the measured U and a_x = 0 and the
    current wheel angle. ``U`` is the measured speed (used by the braking fallback).
    """

    x: float
    y: float
    psi: float
    U: float
    V: float
    r: float
    U_carry: float
    a_x_carry: float
    delta_f_carry: float

    @classmethod
    def first(
        cls,
        x: float,
        y: float,
        psi: float,
        U: float,
        V: float = 0.0,
        r: float = 0.0,
        delta_f: float = 0.0,
    ) -> PlanningState:
        """The first step: no previous plan, carry the measured U, a_x = 0 and delta_f."""
        return cls(
            x=x, y=y, psi=psi, U=U, V=V, r=r, U_carry=U, a_x_carry=0.0, delta_f_carry=delta_f
        )

    @classmethod
    def measured(
        cls, x: float, y: float, psi: float, U: float, V: float, r: float, previous: Plan
    ) -> PlanningState:
        """A later step: measurements plus the previous plan's U, a_x, delta_f at t_exec."""
        U_c, a_c, d_c = previous.carry_over()
        return cls(x=x, y=y, psi=psi, U=U, V=V, r=r, U_carry=U_c, a_x_carry=a_c, delta_f_carry=d_c)

    def xi0(self, origin: tuple[float, float], constant_speed: bool) -> np.ndarray:
        """[x, y, psi, U, V, r, delta_f, a_x] in the frame translated to ``origin``."""
        a_x = 0.0 if constant_speed else self.a_x_carry
        return np.array(
            [
                self.x - origin[0],
                self.y - origin[1],
                self.psi,
                self.U_carry,
                self.V,
                self.r,
                self.delta_f_carry,
                a_x,
            ]
        )


@dataclass(frozen=True)
class Trajectory:
    """A trajectory sampled in time (world coordinates) with its rear tire loads F_zrl, F_zrr."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    U: np.ndarray
    V: np.ndarray
    r: np.ndarray
    delta_f: np.ndarray
    a_x: np.ndarray
    F_zrl: np.ndarray
    F_zrr: np.ndarray

    @property
    def T_p(self) -> float:
        return float(self.t[-1])

    def states(self) -> np.ndarray:
        """(8, n) rows in the planning model's state order."""
        return np.vstack([getattr(self, name) for name in TRAJECTORY_FIELDS])

    def at(self, t: float | np.ndarray, name: str) -> np.ndarray:
        """Linear interpolation of one field (held constant past the end)."""
        return np.interp(t, self.t, getattr(self, name))

    def after(self, t0: float) -> Trajectory:
        """The part from t0 on, with time restarted at 0."""
        keep = self.t >= t0
        start = {name: self.at(t0, name) for name in (*TRAJECTORY_FIELDS, "F_zrl", "F_zrr")}
        values = {
            name: np.concatenate(([start[name]], getattr(self, name)[keep])) for name in start
        }
        return Trajectory(t=np.concatenate(([0.0], self.t[keep] - t0)), **values)


@dataclass(frozen=True)
class Commands:
    """What the vehicle executes over [0, t_exec]: steering angle, speed and acceleration."""

    t: np.ndarray
    delta_f: np.ndarray
    U: np.ndarray
    a_x: np.ndarray

    @property
    def t_exec(self) -> float:
        return float(self.t[-1])

    def at(self, t: float) -> tuple[float, float, float]:
        """(delta_f, U, a_x) at time t (linear interpolation, held past the end)."""
        return (
            float(np.interp(t, self.t, self.delta_f)),
            float(np.interp(t, self.t, self.U)),
            float(np.interp(t, self.t, self.a_x)),
        )


@dataclass(frozen=True)
class Candidate:
    """One OCP: its sub-region sequence, solver outcome and trajectory sampled for drawing.

    ``success``: usable (IPOPT converged, or stopped by its cap at an iterate that meets every
    constraint: then ``converged`` is False) with sub-region slack within the tolerance.
    ``feasible``: converged or stopped at such an iterate, whatever its slack.
    ``work_s``: the solver work it took in work seconds (``agv_core.planning.budget``), whatever
    the budget; ``solve_time_s`` is the wall time.
    ``max_violation``: largest sub-region slack at a node [m]; ``initial_guess``: "shifted"
    (previous solution of this shape, primal and dual warm start), "rephased" (previous solution
    re-cut into the new phases, primal only), "polyline" (cold) or "none" (not solved).
    ``warm_started``: solved with IPOPT's warm start (the continuation of the executed plan).
    ``lower_bound``: with pruning on, the bound on J it was ordered and pruned by
    (``agv_core.planning.bound``); NaN without. A pruned candidate has the status
    ``PRUNED`` and was not solved.
    """

    sequence: tuple[int, ...]
    status: str
    success: bool
    cost: float
    solve_time_s: float
    iterations: int
    trajectory: Trajectory | None
    max_violation: float = float("nan")
    initial_guess: str = "none"
    converged: bool = False
    feasible: bool = False
    solution: object | None = field(default=None, repr=False, compare=False)
    work_s: float = 0.0
    lower_bound: float = float("nan")
    warm_started: bool = False


@dataclass(frozen=True)
class Plan:
    """Every candidate of one step, the chosen one and the commands to execute.

    ``chosen`` indexes ``candidates``, or is None for a fallback. ``trajectory`` is what the
    vehicle follows (the chosen candidate's, or the fallback's). ``step_time_s`` is the step's
    wall time, ``step_work_s`` the solver work of all its solves (work seconds).
    """

    candidates: tuple[Candidate, ...]
    chosen: int | None
    trajectory: Trajectory
    commands: Commands
    is_fallback: bool
    reason: str
    step_time_s: float = 0.0
    step_work_s: float = 0.0

    @property
    def best(self) -> Candidate | None:
        return None if self.chosen is None else self.candidates[self.chosen]

    def carry_over(self) -> tuple[float, float, float]:
        """U, a_x, delta_f at the end of the executed part: the next step's Eq. (3) values."""
        t = self.commands.t_exec
        return (
            float(self.trajectory.at(t, "U")),
            float(self.trajectory.at(t, "a_x")),
            float(self.trajectory.at(t, "delta_f")),
        )
