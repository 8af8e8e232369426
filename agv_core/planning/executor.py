"""Running IPOPT solves: in this process, or spread over persistent worker processes.

A ``SolveJob`` is everything one OCP solve needs (solver key and numeric arguments); a failed
solve is a result, not an exception (``SOLVE_ERRORS``), and a bug in a worker is raised in the
parent (``WorkerError``). Jobs run in order under a step budget (``agv_core.planning.budget``):
a job whose cap does not fit what is left is skipped. With the work budget the parallel executor
keeps exactly the results a serial run would keep, so the plan does not depend on the number of
workers. Threads would not help: IPOPT serialises its MUMPS calls behind a global lock,
so the parallel executor uses processes, each with its own solver cache.
"""

from __future__ import annotations

import multiprocessing as mp
import time
import traceback
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agv_core.interrupts import raise_if_requested
from agv_core.planning.budget import StepBudget, WorkBudget
from agv_core.planning.solver_cache import SolverCache, SolverKey
from agv_core.vehicle.params import VehicleParams

SKIPPED = "Skipped_Step_Time_Cap"
SOLVE_ERRORS = (RuntimeError, OSError)
"""What building and running a solver raises when the solve, not the code, fails: RuntimeError
from CasADi (nlpsol construction, an evaluation error, arguments of the wrong size) and OSError
from the compiled-library folder (codegen)."""


class WorkerError(Exception):
    """An exception in a worker process, raised again in the parent (the worker stays up)."""


@dataclass(frozen=True)
class SolveJob:
    key: SolverKey
    args: dict[str, np.ndarray] = field(repr=False)


@dataclass(frozen=True)
class SolveResult:
    status: str
    iterations: int
    solve_time_s: float
    x: np.ndarray | None = field(default=None, repr=False)
    f: float = float("inf")
    lam_x: np.ndarray | None = field(default=None, repr=False)
    lam_g: np.ndarray | None = field(default=None, repr=False)
    built: int = 0
    g: np.ndarray | None = field(default=None, repr=False)


def run_job(cache: SolverCache, job: SolveJob) -> SolveResult:
    """Solve one OCP; a ``SOLVE_ERRORS`` exception becomes a result with status "Error: ...",
    a Ctrl-C during the solve a KeyboardInterrupt; anything else is a bug and raises."""
    builds = cache.builds
    t0 = time.perf_counter()
    try:
        solver = cache.solver(job.key)
        t0 = time.perf_counter()
        out = solver(**job.args)
        elapsed = time.perf_counter() - t0
        stats = solver.stats()
        status = str(stats.get("return_status", "unknown"))
        raise_if_requested(status)
        return SolveResult(
            status,
            int(stats.get("iter_count", 0)),
            elapsed,
            np.asarray(out["x"]).ravel(),
            float(out["f"]),
            np.asarray(out["lam_x"]).ravel(),
            np.asarray(out["lam_g"]).ravel(),
            cache.builds - builds,
            np.asarray(out["g"]).ravel(),
        )
    except SOLVE_ERRORS as error:  # a failed solve must never stop the loop
        return SolveResult(f"Error: {error}", 0, time.perf_counter() - t0, built=0)


def _skipped() -> SolveResult:
    return SolveResult(SKIPPED, 0, 0.0)


class SerialExecutor:
    """Solves one job after the other in this process; skips a job whose time cap would end
    past the step budget."""

    def __init__(self, cache: SolverCache) -> None:
        self.cache = cache

    def run(self, jobs: list[SolveJob], budget: StepBudget) -> list[SolveResult]:
        return _run_within(self.cache, jobs, budget)

    def build(self, keys: list[SolverKey]) -> int:
        """Build the solvers of ``keys`` now; returns how many were new."""
        before = self.cache.builds
        for key in keys:
            self.cache.solver(key)
        return self.cache.builds - before

    def close(self) -> None:
        """Nothing to release."""


def _run_within(cache: SolverCache, jobs: list[SolveJob], budget: StepBudget) -> list:
    """Run the jobs in order, skipping one whose cap does not fit what is left of the budget."""
    out = []
    for job in jobs:
        if budget.admits(job.key):
            result = run_job(cache, job)
            budget.spend(job.key, result.iterations)
            out.append(result)
        else:
            out.append(_skipped())
    return out


def _as_if_serial(
    jobs: list[SolveJob], results: list[SolveResult], budget: StepBudget
) -> list[SolveResult]:
    """The results a serial run under ``budget`` would have kept, the rest skipped.

    Each worker ran its share under its own copy of the work budget, which has at least as much
    left at every job as the serial run would, so every job the serial run admits was solved.
    """
    if not isinstance(budget, WorkBudget):
        return results
    out = []
    for job, result in zip(jobs, results, strict=True):
        if result.status != SKIPPED and budget.admits(job.key):
            budget.spend(job.key, result.iterations)
            out.append(result)
        else:
            out.append(_skipped())
    return out


def _worker(vehicle: VehicleParams, conn: Any) -> None:
    cache = SolverCache(vehicle)
    while True:
        message = conn.recv()
        if message is None:
            return
        try:
            answer = _answer(cache, message)
        except Exception:  # a bug: the parent raises it, this worker must not die with it
            answer = WorkerError(traceback.format_exc())
        conn.send(answer)


def _answer(cache: SolverCache, message: tuple) -> Any:
    """How many solvers a "build" message built, or the results of a "solve" message."""
    if message[0] == "build":
        before = cache.builds
        for key in message[1]:
            cache.solver(key)
        return cache.builds - before
    return _run_within(cache, *message[1:])


def _received(answers: list[Any]) -> list[Any]:
    """The workers' answers; the first ``WorkerError`` among them raised (after every worker
    answered, so the pipes stay in step)."""
    for answer in answers:
        if isinstance(answer, WorkerError):
            raise answer
    return answers


class ProcessExecutor:
    """Persistent worker processes (spawned), jobs dealt out round-robin, results in order."""

    def __init__(self, vehicle: VehicleParams, workers: int = 2) -> None:
        context = mp.get_context("spawn")
        self._conns = []
        self._procs = []
        for _ in range(workers):
            parent, child = context.Pipe()
            proc = context.Process(target=_worker, args=(vehicle, child), daemon=True)
            proc.start()
            self._conns.append(parent)
            self._procs.append(proc)

    def run(self, jobs: list[SolveJob], budget: StepBudget) -> list[SolveResult]:
        n = len(self._conns)
        shares = [jobs[i::n] for i in range(n)]
        for conn, share in zip(self._conns, shares, strict=True):
            if share:
                conn.send(("solve", share, budget))
        answers = _received(
            [conn.recv() if share else [] for conn, share in zip(self._conns, shares, strict=True)]
        )
        results: list[SolveResult] = [_skipped()] * len(jobs)
        for i, answer in enumerate(answers):
            for k, result in enumerate(answer):
                results[i + k * n] = result
        return _as_if_serial(jobs, results, budget)

    def build(self, keys: list[SolverKey]) -> int:
        """Build the solvers of ``keys`` in every worker; returns how many were new in all."""
        for conn in self._conns:
            conn.send(("build", keys))
        return sum(_received([conn.recv() for conn in self._conns]))

    def close(self) -> None:
        for conn in self._conns:
            conn.send(None)
        for proc in self._procs:
            proc.join(timeout=5)
