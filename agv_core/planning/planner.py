"""The control-commands generator of paper Fig. 1: one OCP per sequence, comparator, fallback.

``Planner.plan`` solves the multi-phase OCP (Eq. 1-13, cost Eq. 26-31) for every candidate
sub-region sequence, warm-started from the previous step's solutions, executes the cheapest
success, and never raises on a failed solve: with no success it reuses the rest of the previous
plan if that stays in the new safe region, else it brakes.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from agv_core.planning.budget import StepBudget, solve_work, step_budget
from agv_core.planning.executor import (
    SKIPPED,
    ProcessExecutor,
    SerialExecutor,
    SolveJob,
    SolveResult,
)
from agv_core.planning.fallback import (
    PATH_BRAKING,
    braking_time,
    braking_trajectory,
    rear_load,
    reusable_rest,
    straight_braking,
)
from agv_core.planning.halfplanes import (
    HalfPlaneRegion,
    SafeRegionTest,
    local_padded_rows,
    rows_of,
    union_test,
)
from agv_core.planning.ocp import IU, MultiPhaseOCP, OCPBounds, OCPParameters, OCPShape
from agv_core.planning.plan import Candidate, Goal, Plan, PlanningState
from agv_core.planning.settings import PlannerSettings, horizon_floor, ipopt_dict
from agv_core.planning.solution import CollocatedSolution, commands_from, exact_commands, sample
from agv_core.planning.solver_cache import SolverCache, SolverKey
from agv_core.planning.stoplines import heading_weights
from agv_core.planning.warmstart import Guess, best_guess, cold_guess
from agv_core.vehicle.envelope import a_x_min
from agv_core.vehicle.params import VehicleParams

SUCCESS_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
CAP_STATUSES = (
    "Maximum_Iterations_Exceeded",
    "Maximum_WallTime_Exceeded",
    "Maximum_CpuTime_Exceeded",
)
FEASIBLE_TOL = 1e-3  # largest constraint violation of a usable capped iterate
MIN_DEGREE = 3  # LGR points per interval when the node budget is spread over many phases


def _violation(g: np.ndarray | None, prepared: _Prepared) -> float:
    """Largest violation of the NLP's constraint rows at an iterate."""
    if g is None or not np.all(np.isfinite(g)):
        return math.inf
    return float(max(np.max(prepared.lbg - g), np.max(g - prepared.ubg), 0.0))


def _unposable(label: tuple[int, ...]) -> Candidate:
    return Candidate(
        sequence=label,
        status="Error: sequence not posable",
        success=False,
        cost=math.inf,
        solve_time_s=0.0,
        iterations=0,
        trajectory=None,
    )


def far_lines(rows: np.ndarray) -> np.ndarray:
    """1 for the rows of a sub-region (local frame, origin at the sensor) that close it ahead,
    0 for the others: the lines the origin lies strictly inside of, i.e. its far lines, not
    the rays through the sensor, a near line behind a corner, or padding."""
    real = np.hypot(rows[:, 0], rows[:, 1]) > 0.5
    return (real & (rows[:, 2] > 1e-3)).astype(float)


def choose(candidates: Sequence[Candidate]) -> int | None:
    """The comparator: index of the successful candidate with the lowest cost J, or None."""
    best = None
    for i, c in enumerate(candidates):
        if c.success and math.isfinite(c.cost) and (best is None or c.cost < candidates[best].cost):
            best = i
    return best


@dataclass(frozen=True)
class _Prepared:
    ocp: MultiPhaseOCP
    guess: str
    lbg: np.ndarray
    ubg: np.ndarray


@dataclass(frozen=True)
class _Step:
    """What every candidate of one step shares."""

    state: PlanningState
    origin: tuple[float, float]
    xi0: np.ndarray
    goal: np.ndarray
    phi_g: float
    T_p_min: float
    elapsed: float
    budget: StepBudget = field(compare=False)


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
        keys = [
            self._key(OCPShape(n, iv, self._degree(n, iv, dg), s.max_lines), warm)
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
    ) -> Plan:
        """Solve every sequence, compare, and return the plan to execute (never raises on a solve).

        ``labels`` name each sequence by its sub-region indices (default: position in the list,
        phase by phase); ``elapsed`` is the time since the previous call (default t_exec);
        ``safe_region`` decides whether the previous plan's rest may be reused (default: the
        union of the given sub-regions). ``closed`` marks the sequences whose last sub-region is
        closed by a seen obstacle (default: none): in variable-speed mode their plan must end
        where the truck can still brake to rest before its far lines (``far_lines``).
        """
        start = self.clock()
        s = self.settings
        step = self._step(state, goal, s.t_exec if elapsed is None else elapsed)
        if self.previous is not None:
            self._memory_age += step.elapsed
        if labels is None:
            labels = [tuple(range(len(seq))) for seq in sequences]
        labels = [tuple(label) for label in labels]
        closed = [False] * len(sequences) if closed is None else [bool(c) for c in closed]
        candidates = self._candidates(step, sequences, labels, closed)
        chosen = choose(candidates)
        if chosen is None:
            plan = self._fallback(step, candidates, sequences, safe_region)
        else:
            best = candidates[chosen]
            plan = Plan(
                candidates, chosen, best.trajectory,
                exact_commands(best.solution, s.t_exec), False, "cheapest successful candidate",
            )  # fmt: skip
            self._memory = [c.solution for c in candidates if c.success]
            self._memory_age = 0.0
        work = sum(c.work_s for c in candidates)
        plan = replace(plan, step_time_s=self.clock() - start, step_work_s=work)
        self.previous = plan
        return plan

    # ----- one step -----
    def _step(self, state: PlanningState, goal: Goal, elapsed: float) -> _Step:
        s = self.settings
        origin = (state.x, state.y)
        constant = s.mode == "constant"
        xi0 = state.xi0(origin, constant)
        xi0[3] = U0 = max(xi0[3], s.U_floor)
        return _Step(
            state=state,
            origin=origin,
            xi0=xi0,
            goal=np.array([goal.x - origin[0], goal.y - origin[1]]),
            phi_g=goal.phi_g,
            T_p_min=horizon_floor(U0, float(a_x_min(U0, self.vehicle.envelope)), s),
            elapsed=elapsed,
            budget=step_budget(s.budget, s.step_time_cap),
        )

    def _candidates(
        self,
        step: _Step,
        sequences: Sequence[Sequence[HalfPlaneRegion]],
        labels: list[tuple[int, ...]],
        closed: list[bool],
    ) -> tuple[Candidate, ...]:
        """One candidate per sequence, its first max_phases sub-regions (all of them safe; a
        sequence cut short no longer ends in its closed sub-region).

        If none succeeds, the warm-started ones that failed are solved again from a cold
        polyline guess while the step budget lasts.
        """
        keep = self.settings.max_phases
        closed = [c and len(seq) <= keep for c, seq in zip(closed, sequences, strict=True)]
        sequences = [list(seq)[:keep] for seq in sequences]
        labels = [label[:keep] for label in labels]
        out = self._solve_all(step, sequences, labels, closed, cold=False)
        if any(c.success for c in out):
            return out
        retry = [i for i, c in enumerate(out) if c.initial_guess in ("shifted", "rephased")]
        again = self._solve_all(
            step, [sequences[i] for i in retry], [labels[i] for i in retry],
            [closed[i] for i in retry], cold=True,
        )  # fmt: skip
        out = list(out)
        for i, candidate in zip(retry, again, strict=True):
            if candidate.success or candidate.status != SKIPPED:
                out[i] = replace(candidate, work_s=candidate.work_s + out[i].work_s)
        return tuple(out)

    def _solve_all(
        self,
        step: _Step,
        sequences: list[list[HalfPlaneRegion]],
        labels: list[tuple[int, ...]],
        closed: list[bool],
        cold: bool,
    ) -> tuple[Candidate, ...]:
        prepared = [
            self._prepared(step, seq, stop, cold)
            for seq, stop in zip(sequences, closed, strict=True)
        ]
        jobs = [p[0] for p in prepared if p is not None]
        results = iter(self.executor.run(jobs, step.budget))
        out = []
        for label, p in zip(labels, prepared, strict=True):
            if p is None:
                out.append(_unposable(label))
            else:
                result = next(results)
                self.builds += result.built
                out.append(self._finish(step, label, p[1], result))
        return tuple(out)

    def _shape(self, sequence: Sequence[HalfPlaneRegion], U0: float) -> OCPShape:
        s = self.settings
        most = max(len(rows_of(r)) for r in sequence)
        n_lines = s.max_lines if most <= s.max_lines else 4 * math.ceil(most / 4)
        intervals, degree = self._mesh(U0)
        n = len(sequence)
        return OCPShape(n, intervals, self._degree(n, intervals, degree), n_lines)

    def _mesh(self, U0: float) -> tuple[int, int]:
        """Intervals and LGR points per interval of a step starting at U0 (``coarse_speed``)."""
        s = self.settings
        if s.coarse_speed <= U0:
            return s.coarse_intervals, s.coarse_degree
        return s.intervals, s.degree

    def _degree(self, n_phases: int, intervals: int, degree: int) -> int:
        """LGR points per interval: ``degree``, fewer when max_total_nodes must be shared."""
        share = self.settings.max_total_nodes // (n_phases * intervals)
        return min(degree, max(MIN_DEGREE, share))

    def _key(self, shape: OCPShape, warm: bool) -> SolverKey:
        s = self.settings
        options = tuple(ipopt_dict(s, warm).items())
        cap = s.warm_solve_time_cap if warm else s.solve_time_cap
        return SolverKey(shape, warm, options, cap, s.budget, self.symbolic, s.codegen)

    def _prepared(
        self, step: _Step, sequence: Sequence[HalfPlaneRegion], closed: bool, cold: bool
    ) -> tuple[SolveJob, _Prepared] | None:
        """The solve job of one sequence and what its result needs; None if it cannot be posed."""
        try:
            return self._prepare(step, sequence, closed, cold)
        except Exception:  # a bad sequence is a failed candidate, not a crash
            return None

    def _prepare(
        self, step: _Step, sequence: Sequence[HalfPlaneRegion], closed: bool, cold: bool
    ) -> tuple[SolveJob, _Prepared]:
        """A sequence that ends in a closed sub-region (``closed``) must end where the truck
        can still brake to rest before that sub-region's far lines (``far_lines``); in
        variable-speed mode only (at constant speed the truck cannot brake)."""
        s = self.settings
        shape = self._shape(sequence, float(step.xi0[IU]))
        ocp = self.cache.ocp(shape, self.symbolic)
        rows = local_padded_rows(sequence, step.origin, shape.n_lines)
        guess = (
            cold_guess(ocp, step.xi0, rows, step.goal, s) if cold else self._guess(ocp, step, rows)
        )
        warm = (
            s.warm_start_duals
            and guess.kind == "shifted"
            and self._continues_executed(guess.source)
        )
        key = self._key(shape, warm)
        stop = None
        if closed and s.mode == "variable":
            stop = heading_weights(far_lines(rows[-1]), rows[-1], float(step.xi0[2]))
        params = OCPParameters(
            step.xi0,
            step.goal,
            step.phi_g,
            rows,
            s.weights,
            s.U_threshold,
            s.R_lidar,
            stop,
            s.stop_decel_share * self._stop_decel,
        )
        bounds = ocp.bounds(
            OCPBounds(s.mode == "constant", step.T_p_min, s.T_p_max, s.T_phase_min, s.U_floor)
        )
        args = {"x0": ocp.pack(guess.nodes), "p": params.vector(), **bounds}
        if warm:
            args.update(lam_x0=guess.source.lam_x, lam_g0=guess.source.lam_g)
        return SolveJob(key, args), _Prepared(ocp, guess.kind, bounds["lbg"], bounds["ubg"])

    def _continues_executed(self, source: CollocatedSolution | None) -> bool:
        """Whether a guess comes from the plan the truck executed.

        Only that candidate's optimum moves little in one step, so only it gets IPOPT's warm
        start (mu_init 1e-5, the previous multipliers); every other guess starts IPOPT cold
        (mu_init 0.1). Measured (docs/decisions.md): warm-starting IPOPT on a candidate the truck
        did not follow needed 40+ iterations or failed where a cold start converged.
        """
        best = None if self.previous is None else self.previous.best
        return source is not None and best is not None and source is best.solution

    def _finish(
        self, step: _Step, label: tuple[int, ...], prepared: _Prepared, result: SolveResult
    ) -> Candidate:
        s, ocp = self.settings, prepared.ocp
        work = 0.0 if result.status == SKIPPED else solve_work(ocp.n_w, result.iterations)
        if result.x is None:
            return Candidate(
                sequence=label,
                status=result.status,
                success=False,
                cost=math.inf,
                solve_time_s=result.solve_time_s,
                iterations=result.iterations,
                trajectory=None,
                initial_guess=prepared.guess,
                work_s=work,
            )
        nodes = ocp.unpack(result.x, step.xi0)
        solution = CollocatedSolution(
            ocp.shape, ocp.mesh, nodes, step.origin, result.lam_x, result.lam_g
        )
        max_violation = float(np.max(nodes.slack, initial=0.0))
        cost = result.f if math.isfinite(result.f) else math.inf
        converged = result.status in SUCCESS_STATUSES
        feasible = converged or (
            result.status in CAP_STATUSES and _violation(result.g, prepared) <= FEASIBLE_TOL
        )
        success = feasible and max_violation <= s.max_region_violation and math.isfinite(cost)
        return Candidate(
            sequence=label,
            status=result.status,
            success=success,
            cost=cost,
            solve_time_s=result.solve_time_s,
            iterations=result.iterations,
            trajectory=sample(solution, self.vehicle, s.samples),
            max_violation=max_violation,
            initial_guess=prepared.guess,
            converged=converged,
            solution=solution,
            work_s=work,
        )

    def _guess(self, ocp: MultiPhaseOCP, step: _Step, rows: np.ndarray) -> Guess:
        s = self.settings
        memory = self._memory if s.warm_start else []
        return best_guess(
            memory, self._memory_age, ocp, step.xi0, rows, step.origin, step.goal, s, step.T_p_min
        )

    def _fallback(
        self,
        step: _Step,
        candidates: tuple[Candidate, ...],
        sequences: Sequence[Sequence[HalfPlaneRegion]],
        safe_region: SafeRegionTest | None,
    ) -> Plan:
        s = self.settings
        safe = safe_region or union_test(
            [r for seq in sequences for r in seq], s.max_region_violation
        )
        previous = self.previous
        if previous is not None and not previous.is_fallback:
            rest = reusable_rest(previous.trajectory, step.elapsed, s.t_exec, safe)
            if rest is not None:
                return Plan(
                    candidates, None, rest, commands_from(rest, s.t_exec), True,
                    "no candidate succeeded: reusing the rest of the previous plan",
                )  # fmt: skip
        if previous is not None and previous.trajectory.T_p > step.elapsed:
            path = previous.trajectory.after(step.elapsed)
            duration = braking_time(step.state, self.vehicle, s, PATH_BRAKING)
            along = braking_trajectory(step.state, self.vehicle, duration, path=path)
            loaded = rear_load(along) >= self.vehicle.F_z_threshold
            if loaded and bool(np.all(safe(along.x, along.y))):
                return Plan(
                    candidates, None, along, commands_from(along, s.t_exec), True,
                    "no candidate succeeded: braking along the previous plan's path",
                )  # fmt: skip
        braking = straight_braking(step.state, self.vehicle, s)
        return Plan(
            candidates, None, braking, commands_from(braking, s.t_exec), True,
            "no candidate succeeded and the previous plan leaves the safe region: braking",
        )  # fmt: skip
