"""The candidates of paper Fig. 1: one multi-phase OCP (Eq. 1-13, cost Eq. 26-31) per sequence.

Each sequence of sub-regions is posed (``pose``: shape, initial guess, parameters and bounds),
solved by the executor under the step's budget, and scored (``score``): a ``Candidate`` with
its status, cost J and trajectory. A sequence that cannot be posed is a failed candidate.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from functools import partial

import numpy as np

from agv_core.planning.bound import Reach, lower_bound, step_reach
from agv_core.planning.budget import StepBudget, solve_work, step_budget
from agv_core.planning.executor import (
    SKIPPED,
    ProcessExecutor,
    SerialExecutor,
    SolveJob,
    SolveResult,
)
from agv_core.planning.footprint import Circles, body_rows, body_violation, footprint_circles
from agv_core.planning.halfplanes import HalfPlaneRegion, excess, local_padded_rows, rows_of
from agv_core.planning.ocp import (
    IPSI,
    IU,
    IX,
    IY,
    MultiPhaseOCP,
    OCPBounds,
    OCPParameters,
    OCPShape,
)
from agv_core.planning.plan import PRUNED, Candidate, Goal, PlanningState
from agv_core.planning.settings import PlannerSettings, horizon_floor, ipopt_dict
from agv_core.planning.solution import CollocatedSolution, sample
from agv_core.planning.solver_cache import SolverCache, SolverKey
from agv_core.planning.stoplines import heading_weights
from agv_core.planning.transcription import NodeSolution
from agv_core.planning.warmstart import Guess, best_guess, cold_guess, node_violation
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
UNPOSABLE = (ValueError, RuntimeError)
"""What posing a sequence raises when the sequence is to blame: ValueError for its geometry
(A, B, C of different lengths, no sub-region, NaN or inf rows refused by the guess's LP, numbers
that are not numbers) and RuntimeError from CasADi building the OCP of a new shape."""


@dataclass(frozen=True)
class Solvers:
    """Where the candidates are solved: the OCPs and solvers by shape, the executor that runs
    the solves, and the symbolic type of new OCPs ("SX", "MX", "MX+expand")."""

    cache: SolverCache
    executor: SerialExecutor | ProcessExecutor
    symbolic: str = "SX"


@dataclass(frozen=True)
class WarmStarts:
    """The previous step's successful solutions, how long ago they were found [s], and the
    one the truck executed (the only one that gets IPOPT's dual warm start)."""

    solutions: tuple[CollocatedSolution, ...] = ()
    age: float = 0.0
    executed: CollocatedSolution | None = None


@dataclass(frozen=True)
class Step:
    """What every candidate of one step shares.

    ``xi0`` is the Eq. (3) state and ``goal`` the goal's position, both in the frame translated
    to ``origin`` (the truck's position); ``T_p_min`` the horizon floor (Eq. 13); ``U_floor``
    the lowest planned speed (``PlannerSettings.speed_floor``) and ``s_max`` the steering-rate
    bound (``PlannerSettings.steer_rate``);
    ``stop_decel`` the largest deceleration of the envelope (Eq. 9, 25), which the truck may
    use a share of to stop before a closed sub-region's far lines; ``reach`` how far from the
    start a plan can end by each time (pruning only, ``bound.step_reach``).
    """

    settings: PlannerSettings
    vehicle: VehicleParams
    state: PlanningState
    origin: tuple[float, float]
    xi0: np.ndarray
    goal: np.ndarray
    phi_g: float
    T_p_min: float
    elapsed: float
    stop_decel: float
    warm: WarmStarts
    budget: StepBudget = field(compare=False)
    reach: Reach | None = field(default=None, compare=False)
    U_floor: float = 0.0
    s_max: float | None = None


def new_step(
    settings: PlannerSettings,
    vehicle: VehicleParams,
    state: PlanningState,
    goal: Goal,
    elapsed: float,
    stop_decel: float,
    warm: WarmStarts,
) -> Step:
    """The step from ``state``: the initial speed raised to ``speed_floor``, the horizon floor at
    that speed, a fresh budget (and, with pruning, the reach)."""
    s = settings
    origin = (state.x, state.y)
    xi0 = state.xi0(origin, s.mode == "constant")
    floor = s.speed_floor(float(xi0[IU]))
    s_max = s.steer_rate(float(xi0[IU]), vehicle)
    xi0[IU] = U0 = max(xi0[IU], floor)
    return Step(
        settings=s,
        vehicle=vehicle,
        state=state,
        origin=origin,
        xi0=xi0,
        goal=np.array([goal.x - origin[0], goal.y - origin[1]]),
        phi_g=goal.phi_g,
        T_p_min=horizon_floor(U0, float(a_x_min(U0, vehicle.envelope)), s),
        elapsed=elapsed,
        stop_decel=stop_decel,
        warm=warm,
        budget=step_budget(s.budget, s.step_time_cap),
        reach=step_reach(s, vehicle, xi0) if s.prune else None,
        U_floor=floor,
        s_max=s_max,
    )


def far_lines(rows: np.ndarray) -> np.ndarray:
    """1 for the rows of a sub-region (local frame, origin at the sensor) that close it ahead,
    0 for the others: the lines the origin lies strictly inside of, i.e. its far lines, not
    the rays through the sensor, a near line behind a corner, or padding."""
    real = np.hypot(rows[:, 0], rows[:, 1]) > 0.5
    return (real & (rows[:, 2] > 1e-3)).astype(float)


# ----- the shape and the solver of an OCP -----
def mesh(settings: PlannerSettings, U0: float) -> tuple[int, int]:
    """Intervals and LGR points per interval of a step starting at U0 (``coarse_speed``)."""
    s = settings
    if s.coarse_speed <= U0:
        return s.coarse_intervals, s.coarse_degree
    return s.intervals, s.degree


def degree(settings: PlannerSettings, n_phases: int, intervals: int, points: int) -> int:
    """LGR points per interval: ``points``, fewer when max_total_nodes must be shared."""
    share = settings.max_total_nodes // (n_phases * intervals)
    return min(points, max(MIN_DEGREE, share))


def shape_of(
    settings: PlannerSettings,
    sequence: Sequence[HalfPlaneRegion],
    U0: float,
    circles: tuple[float, ...] = (),
) -> OCPShape:
    """Phases, mesh and lines per sub-region (``max_lines``, or the most a sub-region has
    rounded up to a multiple of 4) of a sequence's OCP, for the body circles at ``circles``
    (none: the point)."""
    s = settings
    most = max(len(rows_of(r)) for r in sequence)
    n_lines = s.max_lines if most <= s.max_lines else 4 * math.ceil(most / 4)
    intervals, points = mesh(s, U0)
    n = len(sequence)
    return OCPShape(
        n, intervals, degree(s, n, intervals, points), n_lines, circles, s.low_speed_model
    )


def solver_key(settings: PlannerSettings, shape: OCPShape, warm: bool, symbolic: str) -> SolverKey:
    """The cache key of the warm or cold solver of ``shape`` under these settings."""
    s = settings
    options = tuple(ipopt_dict(s, warm).items())
    cap = s.warm_solve_time_cap if warm else s.solve_time_cap
    return SolverKey(shape, warm, options, cap, s.budget, symbolic, s.codegen, s.solver)


# ----- all candidates of one step -----
def solve_candidates(
    step: Step,
    sequences: Sequence[Sequence[HalfPlaneRegion]],
    labels: Sequence[tuple[int, ...]],
    closed: Sequence[bool],
    solvers: Solvers,
) -> tuple[tuple[Candidate, ...], int]:
    """One candidate per sequence, its first max_phases sub-regions (all of them safe; a
    sequence cut short no longer ends in its closed sub-region), and how many solvers were
    built on the way.

    If none succeeds, the warm-started ones that failed are solved again from a cold
    polyline guess while the step budget lasts.
    """
    keep = step.settings.max_phases
    closed = [c and len(seq) <= keep for c, seq in zip(closed, sequences, strict=True)]
    sequences = [list(seq)[:keep] for seq in sequences]
    labels = [label[:keep] for label in labels]
    out, built = _solve_all(step, sequences, labels, closed, solvers, cold=False)
    if any(c.success for c in out):
        return out, built
    retry = [i for i, c in enumerate(out) if c.initial_guess in ("shifted", "rephased")]
    again, built_again = _solve_all(
        step,
        [sequences[i] for i in retry],
        [labels[i] for i in retry],
        [closed[i] for i in retry],
        solvers,
        cold=True,
    )
    merged = list(out)
    for i, candidate in zip(retry, again, strict=True):
        if candidate.success or candidate.status != SKIPPED:
            merged[i] = replace(candidate, work_s=candidate.work_s + out[i].work_s)
    return tuple(merged), built + built_again


def _solve_all(
    step: Step,
    sequences: list[list[HalfPlaneRegion]],
    labels: list[tuple[int, ...]],
    closed: list[bool],
    solvers: Solvers,
    cold: bool,
) -> tuple[tuple[Candidate, ...], int]:
    posed = [
        _posed(step, seq, stop, solvers, cold) for seq, stop in zip(sequences, closed, strict=True)
    ]
    kept = [(label, p) for label, p in zip(labels, posed, strict=True) if p is not None]
    if step.settings.prune:
        scored = _solve_pruned(step, kept, solvers)
    else:
        results = solvers.executor.run([p[0] for _, p in kept], step.budget)
        scored = [
            (score(step, label, p[1], r), r.built)
            for (label, p), r in zip(kept, results, strict=True)
        ]
    scored_it = iter(scored)
    out, built = [], 0
    for label, p in zip(labels, posed, strict=True):
        if p is None:
            out.append(_unposable(label))
        else:
            candidate, n_built = next(scored_it)
            built += n_built
            out.append(candidate)
    return tuple(out), built


def solve_order(posed: Sequence[tuple[SolveJob, Posed]]) -> list[int]:
    """The order of the pruning comparator: the warm-started continuation of the executed plan
    first, then by ascending lower bound (ties by position)."""
    return sorted(
        range(len(posed)), key=lambda i: (not posed[i][0].key.warm, posed[i][1].lower_bound, i)
    )


def _solve_pruned(
    step: Step, kept: list[tuple[tuple[int, ...], tuple[SolveJob, Posed]]], solvers: Solvers
) -> list[tuple[Candidate, int]]:
    """Solve in ``solve_order``, ``prune_round`` jobs at a time under the step's budget; before
    each round, every candidate whose lower bound is above the lowest cost of a usable
    candidate solved so far is pruned (``PRUNED``). The rounds do not depend on the executor,
    so neither does the plan. The bound with the jerk term is computed only for a candidate
    the bound without it does not prune (``_bound_above``)."""
    posed = [p for _, p in kept]
    remaining, size = solve_order(posed), step.settings.prune_round
    out: list[tuple[Candidate, int] | None] = [None] * len(kept)
    best = math.inf
    while remaining:
        batch, remaining = remaining[:size], remaining[size:]
        results = solvers.executor.run([posed[i][0] for i in batch], step.budget)
        for i, result in zip(batch, results, strict=True):
            candidate = score(step, kept[i][0], posed[i][1], result)
            out[i] = (candidate, result.built)
            if candidate.success:
                best = min(best, candidate.cost)
        kept_on = []
        for i in remaining:
            bound = _bound_above(posed[i][1], best)
            if bound > best:
                out[i] = (_pruned(kept[i][0], bound), 0)
            else:
                kept_on.append(i)
        remaining = kept_on
    return [c for c in out if c is not None]


def _bound_above(posed: Posed, best: float) -> float:
    """The candidate's bound without the jerk term, or, if that is not above ``best`` (a
    finite cost found), the bound with it: computed only where it may prune."""
    bound = posed.lower_bound
    if bound > best or not math.isfinite(best) or posed.refine is None:
        return bound
    return max(bound, posed.refine(cutoff=best))


def _pruned(label: tuple[int, ...], bound: float) -> Candidate:
    return Candidate(
        sequence=label,
        status=PRUNED,
        success=False,
        cost=math.inf,
        solve_time_s=0.0,
        iterations=0,
        trajectory=None,
        lower_bound=bound,
    )


# ----- one candidate: pose, solve (by the executor), score -----
@dataclass(frozen=True)
class Posed:
    """What scoring a candidate's solve needs: its OCP, the kind of its initial guess, the
    bounds of its constraint rows, (pruning only) its lower bound on J without the jerk term
    and the bound with it (``refine(cutoff=...)``, ``bound.lower_bound``), whether IPOPT is
    warm-started, and the sub-region slack [m] it is usable with (``slack_allowed``)."""

    ocp: MultiPhaseOCP
    guess: str
    lbg: np.ndarray
    ubg: np.ndarray
    slack: float
    lower_bound: float = math.nan
    warm: bool = False
    refine: Callable[..., float] | None = field(default=None, compare=False)


def _posed(
    step: Step, sequence: Sequence[HalfPlaneRegion], closed: bool, solvers: Solvers, cold: bool
) -> tuple[SolveJob, Posed] | None:
    """``pose``, or None if the sequence cannot be posed (``UNPOSABLE``)."""
    try:
        return pose(step, sequence, closed, solvers, cold)
    except UNPOSABLE:
        return None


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


def pose(
    step: Step, sequence: Sequence[HalfPlaneRegion], closed: bool, solvers: Solvers, cold: bool
) -> tuple[SolveJob, Posed]:
    """The solve job of one sequence's OCP and what scoring its result needs.

    The guess is the cold polyline (``cold``) or the best of the previous step's solutions.
    A sequence that ends in a closed sub-region (``closed``) must end where the truck can
    still brake to rest before that sub-region's far lines (``far_lines``), each weighted by
    how squarely the truck heads at it (``stoplines.heading_weights``); in variable-speed mode
    only (at constant speed the truck cannot brake).
    """
    s = step.settings
    circles = footprint_circles(s, step.vehicle)
    offsets = circles.offsets if circles is not None else ()
    shape = shape_of(s, sequence, float(step.xi0[IU]), offsets)
    ocp = solvers.cache.ocp(shape, solvers.symbolic)
    rows = local_padded_rows(sequence, step.origin, shape.n_lines)
    guess = cold_guess(ocp, step.xi0, rows, step.goal, s) if cold else _guess(ocp, step, rows)
    nodes, body = guess.nodes, None
    if circles is not None:
        body = body_rows(rows, nodes.X, shape.n_col, circles)
        nodes = _body_slack(nodes, rows, body, circles, shape.n_col)
    warm = s.warm_start_duals and guess.kind == "shifted" and _continues_executed(step, guess)
    key = solver_key(s, shape, warm, solvers.symbolic)
    stop = None
    if closed and s.mode == "variable":
        stop = heading_weights(far_lines(rows[-1]), rows[-1], float(step.xi0[2]))
    params = OCPParameters(
        xi0=step.xi0,
        goal=step.goal,
        phi_g=step.phi_g,
        regions=rows,
        weights=s.weights,
        U_threshold=s.U_threshold,
        R_lidar=s.R_lidar,
        stop_lines=stop,
        stop_decel=s.stop_decel_share * step.stop_decel,
        body_rows=body,
    )
    bounds = ocp.bounds(
        OCPBounds(
            constant_speed=s.mode == "constant",
            T_p_min=step.T_p_min,
            T_p_max=s.T_p_max,
            T_phase_min=s.T_phase_min,
            U_floor=step.U_floor,
            s_max=step.s_max,
        )
    )
    args = {"x0": ocp.pack(nodes), "p": params.vector(), **bounds}
    if warm:
        args.update(lam_x0=guess.source.lam_x, lam_g0=guess.source.lam_g)
    bound, refine = math.nan, None
    start_outside = max(0.0, float(excess(rows[0], np.zeros(1), np.zeros(1))[0]))
    slack = slack_allowed(s, start_outside)
    if step.reach is not None:
        front = offsets[0] if offsets else 0.0
        refine = partial(
            lower_bound, s, step.xi0, step.goal, step.T_p_min, rows[-1], step.reach, front,
            slack=slack,
        )  # fmt: skip
        bound = refine(jerk=False)
    posed = Posed(
        ocp=ocp,
        guess=guess.kind,
        lbg=bounds["lbg"],
        ubg=bounds["ubg"],
        lower_bound=bound,
        warm=warm,
        slack=slack,
        refine=refine,
    )
    return SolveJob(key, args), posed


def _body_slack(
    nodes: NodeSolution, region_rows: np.ndarray, body: np.ndarray, circles: Circles, n_col: int
) -> NodeSolution:
    """The guess with each node's slack the largest violation of its body circles' rows: the
    front circle in its phases' rows, the rear ones in theirs."""
    front = nodes.X.copy()
    d, psi = circles.offsets[0], nodes.X[IPSI]
    front[IX] += d * np.cos(psi)
    front[IY] += d * np.sin(psi)
    slack = np.maximum(
        node_violation(region_rows, front, n_col), body_violation(body, nodes.X, circles.offsets)
    )
    return replace(nodes, slack=slack)


def _guess(ocp: MultiPhaseOCP, step: Step, rows: np.ndarray) -> Guess:
    s = step.settings
    memory = list(step.warm.solutions) if s.warm_start else []
    return best_guess(
        memory, step.warm.age, ocp, step.xi0, rows, step.origin, step.goal, s, step.T_p_min
    )


def _continues_executed(step: Step, guess: Guess) -> bool:
    """Whether a guess comes from the plan the truck executed.

    Only that candidate's optimum moves little in one step, so only it gets IPOPT's warm
    start (mu_init 1e-5, the previous multipliers); every other guess starts IPOPT cold
    (mu_init 0.1). Measured (docs/decisions.md): warm-starting IPOPT on a candidate the truck
    did not follow needed 40+ iterations or failed where a cold start converged.
    """
    executed = step.warm.executed
    return guess.source is not None and executed is not None and guess.source is executed


def _violation(g: np.ndarray | None, posed: Posed) -> float:
    """Largest violation of the NLP's constraint rows at an iterate."""
    if g is None or not np.all(np.isfinite(g)):
        return math.inf
    return float(max(np.max(posed.lbg - g), np.max(g - posed.ubg), 0.0))


def slack_allowed(settings: PlannerSettings, start_outside: float) -> float:
    """The largest sub-region slack [m] of a usable plan: ``max_region_violation``, plus how
    far the start already lies outside its first sub-region (at most as much again). The
    nodes just after the start cannot be farther inside than the start, and braking instead
    would stop the truck out there."""
    tol = settings.max_region_violation
    return tol + min(start_outside, tol)


def score(step: Step, label: tuple[int, ...], posed: Posed, result: SolveResult) -> Candidate:
    """The candidate of a solve: usable (``success``) if IPOPT converged, or stopped at its cap
    at an iterate within ``FEASIBLE_TOL`` of every row, with the sub-region slack (Eq. 22, soft)
    within ``slack_allowed`` and a finite cost J (Eq. 26)."""
    s, ocp = step.settings, posed.ocp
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
            initial_guess=posed.guess,
            work_s=work,
            lower_bound=posed.lower_bound,
            warm_started=posed.warm,
        )
    nodes = ocp.unpack(result.x, step.xi0)
    solution = CollocatedSolution(
        ocp.shape, ocp.mesh, nodes, step.origin, result.lam_x, result.lam_g
    )
    max_violation = float(np.max(nodes.slack, initial=0.0))
    cost = result.f if math.isfinite(result.f) else math.inf
    converged = result.status in SUCCESS_STATUSES
    feasible = converged or (
        result.status in CAP_STATUSES and _violation(result.g, posed) <= FEASIBLE_TOL
    )
    success = feasible and max_violation <= posed.slack and math.isfinite(cost)
    return Candidate(
        sequence=label,
        status=result.status,
        success=success,
        cost=cost,
        solve_time_s=result.solve_time_s,
        iterations=result.iterations,
        trajectory=sample(solution, step.vehicle, s.samples),
        max_violation=max_violation,
        initial_guess=posed.guess,
        converged=converged,
        feasible=feasible,
        solution=solution,
        work_s=work,
        lower_bound=posed.lower_bound,
        warm_started=posed.warm,
    )
