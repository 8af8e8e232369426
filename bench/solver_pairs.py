"""IPOPT and FATROP on the same OCPs: every solve of the bench's IPOPT drive, posed to both.

``bench/solve_time.py``'s default drive is run once with IPOPT, keeping every solve it ran
(solver key and arguments: guess, parameters, bounds). Each of them is then solved by IPOPT and
by FATROP in turn, the order swapping from one OCP to the next, ``--repeats`` times, in this one
process: a change of the machine's load hits both alike. Prints iterations, time per iteration,
the per-OCP time ratio and how the optima compare where both converged. Unlike two drives, both
solvers see the same OCPs (a drive follows its own plans, so two drives part early).

    .venv/bin/python bench/solver_pairs.py [--repeats 3] [--field all] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")  # before casadi loads its BLAS

import numpy as np
from solve_time import FIELDS, VEHICLE, drive, parse, settings_from

from agv_core.planning import Planner
from agv_core.planning.executor import SKIPPED, SerialExecutor, SolveJob
from agv_core.planning.planner import SUCCESS_STATUSES

SOLVERS = ("ipopt", "fatrop")


class RecordingExecutor(SerialExecutor):
    """Solves like ``SerialExecutor`` and keeps every job that was not skipped."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.jobs: list[SolveJob] = []

    def run(self, jobs, budget):
        results = super().run(jobs, budget)
        self.jobs += [j for j, r in zip(jobs, results, strict=True) if r.status != SKIPPED]
        return results


def record(args: argparse.Namespace) -> tuple[Planner, list[SolveJob]]:
    settings = replace(settings_from(args), solver="ipopt")
    planner = Planner(settings, VEHICLE)
    executor = RecordingExecutor(planner.cache)
    planner = Planner(settings, VEHICLE, cache=planner.cache, executor=executor)
    names = list(FIELDS) if args.field == "all" else [args.field]
    for name in names:
        drive(planner, FIELDS[name](), args.steps, args.seed)
    return planner, executor.jobs


def solve(planner: Planner, job: SolveJob, solver: str) -> dict:
    nlpsol = planner.cache.solver(replace(job.key, solver=solver))
    t0 = time.perf_counter()
    out = nlpsol(**job.args)
    elapsed = time.perf_counter() - t0
    stats = nlpsol.stats()
    return {
        "time_s": elapsed,
        "iterations": int(stats["iter_count"]),
        "converged": str(stats["return_status"]) in SUCCESS_STATUSES,
        "f": float(np.asarray(out["f"]).ravel()[0]),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, help="JSON with every solve")
    known, rest = parser.parse_known_args(argv)
    args = parse(rest)
    load_start = os.getloadavg()[0]
    planner, jobs = record(args)
    for key in {replace(j.key, solver=s) for j in jobs for s in SOLVERS}:
        planner.cache.solver(key)  # builds outside the timing
    runs: dict[str, list[list[dict]]] = {s: [] for s in SOLVERS}
    for _ in range(known.repeats):
        rows: dict[str, list[dict]] = {s: [] for s in SOLVERS}
        for i, job in enumerate(jobs):
            for solver in SOLVERS if i % 2 == 0 else SOLVERS[::-1]:
                rows[solver].append(solve(planner, job, solver))
        for s in SOLVERS:
            runs[s].append(rows[s])
    report(jobs, runs, load_start)
    if known.out:
        known.out.write_text(json.dumps(runs))
    return 0


def report(jobs: list[SolveJob], runs: dict[str, list[list[dict]]], load_start: float) -> None:
    n = len(jobs)
    first = {s: runs[s][0] for s in SOLVERS}  # iterations and optima repeat exactly
    load_end = os.getloadavg()[0]
    print(f"{n} OCPs of the IPOPT drive, {len(runs['ipopt'])} repeats, alternating per OCP; "
          f"load average {load_start:.1f} at the start, {load_end:.1f} at the end\n")  # fmt: skip
    print("| solver | converged | iterations | total s (median of repeats) | ms/iteration |")
    print("|---|---|---|---|---|")
    totals = {}
    for s in SOLVERS:
        iterations = sum(r["iterations"] for r in first[s])
        totals[s] = statistics.median(sum(r["time_s"] for r in rows) for rows in runs[s])
        converged = sum(r["converged"] for r in first[s])
        print(f"| {s} | {converged} / {n} ({converged / n:.3f}) | {iterations} | "
              f"{totals[s]:.2f} | {1000 * totals[s] / max(iterations, 1):.2f} |")  # fmt: skip
    ratios = [
        statistics.median(a["time_s"] / b["time_s"] for a, b in zip(ra, rb, strict=True))
        for ra, rb in zip(runs["ipopt"], runs["fatrop"], strict=True)
    ]
    print(f"\nper-OCP time ratio IPOPT / FATROP, median per repeat: "
          f"{', '.join(f'{r:.2f}' for r in ratios)}; total time ratio "
          f"{totals['ipopt'] / totals['fatrop']:.2f}")  # fmt: skip
    both = [(a, b) for a, b in zip(first["ipopt"], first["fatrop"], strict=True)
            if a["converged"] and b["converged"]]  # fmt: skip
    rel = [(b["f"] - a["f"]) / max(abs(a["f"]), 1e-9) for a, b in both]
    if rel:
        print(f"both converged: {len(both)}; FATROP's cost relative to IPOPT's: median "
              f"{statistics.median(rel):+.1e}, within 1e-3: {sum(abs(r) <= 1e-3 for r in rel)}, "
              f"higher by > 1e-2: {sum(r > 1e-2 for r in rel)}, lower by > 1e-2: "
              f"{sum(r < -1e-2 for r in rel)}")  # fmt: skip
    only = {s: sum(first[s][i]["converged"] and not first[o][i]["converged"] for i in range(n))
            for s, o in (("ipopt", "fatrop"), ("fatrop", "ipopt"))}  # fmt: skip
    print(f"converged by IPOPT only: {only['ipopt']}, by FATROP only: {only['fatrop']}")


if __name__ == "__main__":
    raise SystemExit(main())
