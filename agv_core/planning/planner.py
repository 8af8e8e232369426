"""The control-commands generator of paper Fig. 1: one OCP per sequence, comparator, fallback.

``Planner.plan`` solves the multi-phase OCP (Eq. 1-13, cost Eq. 26-31) for every candidate
sub-region sequence, warm-started from the previous step's solutions, executes the cheapest
success, and never raises on a failed solve: with no success it reuses the rest of the previous
plan if that stays in the new safe region, else it brakes (``fallback.py``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from agv_core.planning.candidates import (
    Solvers,
    Step,
    WarmStarts,
    degree,
    new_step,
    solve_candidates,
    solver_key,
)
from agv_core.planning.executor import ProcessExecutor, SerialExecutor
from agv_core.planning.fallback import fallback_plan
from agv_core.planning.footprint import footprint_circles
from agv_core.planning.halfplanes import HalfPlaneRegion, SafeRegionTest, union_test
from agv_core.planning.keep_out import KeepOut
from agv_core.planning.ocp import OCPShape
from agv_core.planning.plan import Candidate, Goal, Plan, PlanningState
from agv_core.planning.room import BrakingRoom
from agv_core.planning.settings import PlannerSettings
from agv_core.planning.solution import CollocatedSolution, exact_commands
from agv_core.planning.solver_cache import SolverCache
from agv_core.vehicle.envelope import a_x_min
from agv_core.vehicle.params import VehicleParams


def choose(candidates: Sequence[Candidate]) -> int | None:
    """The comparator: index of the successful candidate with the lowest cost J, or None."""
    best = None
    for i, c in enumerate(candidates):
        if c.success and math.isfinite(c.cost) and (best is None or c.cost < candidates[best].cost):
            best = i
    return best


def choose_clear(candidates: Sequence[Candidate], keep_out: KeepOut) -> int | None:
    """Index of the cheapest feasible candidate that ``keep_out`` clears, or None."""
    best = None
    for i, c in enumerate(candidates):
        usable = c.feasible and c.trajectory is not None and math.isfinite(c.cost)
        cheaper = best is None or c.cost < candidates[best].cost
        if usable and cheaper and keep_out.clear(c.trajectory):
            best = i
    return best


class Planner:
    """Receding-horizon planner; keeps the previous step's plan and solutions for warm starts.

    ``settings`` may be replaced between steps (``dataclasses.replace``): weights, U_threshold,
    R_lidar and the mode are NLP parameters or bounds and never rebuild a solver.
    """

    def __init__(
        self,
        settings: PlannerSettings | None = None,
        vehicle: VehicleParams | None = None,
        cache: SolverCache | None = None,
        clock: Callable[[], float] = time.perf_counter,
        symbolic: str = "SX",
        executor: SerialExecutor | ProcessExecutor | None = None,
    ) -> None:
        self.settings = settings or PlannerSettings()
        self.vehicle = vehicle or VehicleParams()
        self.cache = cache or SolverCache(self.vehicle)
        self.executor = executor or SerialExecutor(self.cache)
        self.clock = clock
        self.symbolic = symbolic
        self.builds = 0
        self.previous: Plan | None = None
        speeds = np.linspace(0.0, self.vehicle.U_max, 100)
        self._stop_decel = float(np.min(-a_x_min(speeds, self.vehicle.envelope)))
        self._memory: list[CollocatedSolution] = []
        self._memory_age = 0.0

    def warm_up(self, phase_counts: Sequence[int] | None = None) -> int:
        """Build the warm and cold solvers of these phase counts (default 1..max_phases), on
        both meshes, now.

        A build takes 0.1-1 s, more with more phases; a step that needs a new one pays for it.
        With ``codegen = "on"`` the shapes' libraries are compiled here first (minutes on a
        first run, nothing once cached); with "background" they are queued.

        Returns how many solvers were built; later steps of these shapes build nothing.
        """
        s = self.settings
        phase_counts = phase_counts or range(1, s.max_phases + 1)
        meshes = dict.fromkeys(((s.intervals, s.degree), (s.coarse_intervals, s.coarse_degree)))
        circles = footprint_circles(s, self.vehicle)
        offsets = circles.offsets if circles is not None else ()
        keys = [
            solver_key(
                s,
                OCPShape(n, iv, degree(s, n, iv, dg), s.max_lines, offsets, s.low_speed_model),
                warm,
                self.symbolic,
            )
            for n in phase_counts
            for iv, dg in meshes
            for warm in (False, True)
        ]
        for key in keys:
            self.cache.ocp(key.shape, self.symbolic)
        self.cache.prepare(keys)
        built = self.executor.build(keys)
        self.builds += built
        return built

    def reset(self) -> None:
        """Forget the previous plan and its solutions (the next solves start cold)."""
        self.previous = None
        self._memory = []
        self._memory_age = 0.0

    def plan(
        self,
        state: PlanningState,
        sequences: Sequence[Sequence[HalfPlaneRegion]],
        goal: Goal,
        safe_region: SafeRegionTest | None = None,
        labels: Sequence[tuple[int, ...]] | None = None,
        elapsed: float | None = None,
        closed: Sequence[bool] | None = None,
        room: BrakingRoom | None = None,
        keep_out: KeepOut | None = None,
        settings: PlannerSettings | None = None,
    ) -> Plan:
        """Solve every sequence, compare, and return the plan to execute (never raises on a solve).

        ``labels`` name each sequence by its sub-region indices (default: position in the list,
        phase by phase); ``elapsed`` is the time since the previous call (default t_exec);
        ``safe_region`` decides whether the previous plan's rest may be reused (default: the
        union of the given sub-regions). ``closed`` marks the sequences whose last sub-region is
        closed by a seen obstacle (default: none): in variable-speed mode their plan must end
        where the truck can still brake to rest before its far lines (``far_lines``). ``room``
        is where a braking fallback may go (default: with no ``safe_region``, the sequences'
        sub-regions, each sequence a chain to follow, ``room.BrakingRoom.of_sequences``; with
        one, the braking plans are judged by ``safe_region`` alone and follow no chain).
        ``keep_out``: with moving obstacles, a feasible candidate (``Candidate.feasible``) that
        leaves its sub-regions may still be driven if it keeps out of the obstacles at each of
        its times (``keep_out.KeepOut``; the cheapest such one, before any fallback).
        ``settings`` replace the planner's settings for this plan (the step's weights,
        ``approach.weights``, and a turn's speed and range, ``turn.settings_for``).
        """
        start = self.clock()
        elapsed = self.settings.t_exec if elapsed is None else elapsed
        step = self._step(state, goal, elapsed, self.settings if settings is None else settings)
        if labels is None:
            labels = [tuple(range(len(seq))) for seq in sequences]
        labels = [tuple(label) for label in labels]
        closed = [False] * len(sequences) if closed is None else [bool(c) for c in closed]
        solvers = Solvers(cache=self.cache, executor=self.executor, symbolic=self.symbolic)
        candidates, built = solve_candidates(step, sequences, labels, closed, solvers)
        self.builds += built
        chosen = choose(candidates)
        cleared = None
        if chosen is None and keep_out is not None:
            cleared = choose_clear(candidates, keep_out)
        if cleared is not None:
            plan = replace(
                self._execute(candidates, cleared),
                reason="cheapest candidate clear of the moving obstacles at each of its times",
            )
        elif chosen is None:
            safe = safe_region or union_test(
                [r for seq in sequences for r in seq], step.settings.max_region_violation
            )
            if room is None and safe_region is None:
                room = BrakingRoom.of_sequences(sequences)
            plan = fallback_plan(
                candidates, self.previous, state, step.elapsed, safe, self.vehicle, step.settings,
                room, (goal.x, goal.y),
            )  # fmt: skip
        else:
            plan = self._execute(candidates, chosen)
        work = sum(c.work_s for c in candidates)
        plan = replace(plan, step_time_s=self.clock() - start, step_work_s=work)
        self.previous = plan
        return plan

    def _step(
        self, state: PlanningState, goal: Goal, elapsed: float, settings: PlannerSettings
    ) -> Step:
        """The step's shared values, with the previous step's solutions aged by ``elapsed``."""
        if self.previous is not None:
            self._memory_age += elapsed
        best = None if self.previous is None else self.previous.best
        warm = WarmStarts(
            solutions=tuple(self._memory),
            age=self._memory_age,
            executed=None if best is None else best.solution,
        )
        return new_step(settings, self.vehicle, state, goal, elapsed, self._stop_decel, warm)

    def _execute(self, candidates: tuple[Candidate, ...], chosen: int) -> Plan:
        """The chosen candidate's plan; its successful candidates become the next warm starts."""
        best = candidates[chosen]
        self._memory = [c.solution for c in candidates if c.success]
        self._memory_age = 0.0
        return Plan(
            candidates=candidates,
            chosen=chosen,
            trajectory=best.trajectory,
            commands=exact_commands(best.solution, self.settings.t_exec),
            is_fallback=False,
            reason="cheapest successful candidate",
        )
