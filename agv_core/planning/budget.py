"""The compute budget of the planner: solver work that does not depend on the clock, or seconds.

Every OCP solve is capped (``solve_time_cap``, ``warm_solve_time_cap``) and so is each replanning
step (``step_time_cap``). With ``budget = "work"`` (the default) these caps are *work seconds*:
IPOPT iterations, each weighed by the size of its NLP, converted to the seconds they take on the
reference machine (a shared 2-core x86-64 box, casadi 3.8.2, IPOPT with MUMPS, SX, no generated
code). A solve gets ``max_iter`` = the iterations that fit its cap, and a step stops starting
solves once its work is spent. The same input then gives the same plan on any machine and under
any load. With ``budget = "wall"`` the caps are wall-clock seconds (IPOPT's ``max_wall_time`` and
a step deadline), for studying real-time effects; the plan then depends on the machine.

The weights are fitted by ``bench/budget_calibration.py`` over the closed-loop solves of the
shipped scenarios: a solve of an NLP with n variables that runs k iterations takes about
``SOLVE_OVERHEAD_S + k (ITERATION_BASE_S + n ITERATION_PER_VARIABLE_S)`` there (within 15 % for
nine solves in ten).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Literal, Protocol

Budget = Literal["work", "wall"]
BUDGETS: tuple[Budget, ...] = ("work", "wall")

SOLVE_OVERHEAD_S = 1.9e-3
ITERATION_BASE_S = 1.6e-4
ITERATION_PER_VARIABLE_S = 7.0e-6


def iteration_cost(n_variables: int) -> float:
    """Work seconds of one IPOPT iteration on an NLP with ``n_variables`` variables."""
    return ITERATION_BASE_S + n_variables * ITERATION_PER_VARIABLE_S


def solve_work(n_variables: int, iterations: int) -> float:
    """Work seconds of a solve that ran ``iterations`` iterations."""
    return SOLVE_OVERHEAD_S + max(iterations, 0) * iteration_cost(n_variables)


def iterations_within(n_variables: int, cap_s: float) -> int:
    """The most iterations whose work fits ``cap_s`` (at least 1)."""
    return max(1, math.floor((cap_s - SOLVE_OVERHEAD_S) / iteration_cost(n_variables)))


class Capped(Protocol):
    """What the step budget needs to know about a solve job."""

    @property
    def cap_s(self) -> float: ...

    @property
    def n_variables(self) -> int: ...


class StepBudget(Protocol):
    """What is left of one replanning step's budget."""

    def admits(self, job: Capped) -> bool:
        """Whether a solve of ``job`` may start: its whole cap fits what is left."""
        ...

    def spend(self, job: Capped, iterations: int) -> None:
        """Count a finished solve of ``job`` against the budget."""
        ...


@dataclass
class WorkBudget:
    """Work seconds left in a step; a solve is admitted only if its cap fits what is left."""

    left_s: float

    def admits(self, job: Capped) -> bool:
        return job.cap_s <= self.left_s

    def spend(self, job: Capped, iterations: int) -> None:
        self.left_s -= solve_work(job.n_variables, iterations)


@dataclass
class WallBudget:
    """A step deadline on ``time.monotonic`` (the same clock in every process of the machine)."""

    deadline: float

    def admits(self, job: Capped) -> bool:
        return time.monotonic() + job.cap_s <= self.deadline

    def spend(self, job: Capped, iterations: int) -> None:
        """Wall time spends itself."""


def step_budget(kind: Budget, cap_s: float) -> StepBudget:
    """The budget of a step that starts now."""
    if kind == "wall":
        return WallBudget(time.monotonic() + cap_s)
    return WorkBudget(cap_s)
