"""How many cold solves a lower bound on J could save on bench/solve_time.py's drive.

Runs the drive unchanged (the planner solves every candidate) and records, for every step and
candidate, the bound LB of ``agv_core.planning.bound`` (from the candidate's last sub-region,
before any solve: without the reach, with it, and with the reach and the jerk term), its cost
J, whether it was usable, whether it was warm-started and its IPOPT iterations. Then it replays
each step's candidates in the order a pruning comparator would solve them (the warm-started
continuation of the executed plan first, then by ascending LB; the planner orders by the bound
with the reach, so the jerk term's replay does too) and counts the candidates whose LB is
above the best J found before them: those need no solve. Two
orders: one after the other ("serial", the bound checked before every solve) and in rounds of 2
(checked between rounds, as two workers would solve them). Iterations do not depend on the
machine, so neither do these counts. The replay keeps the drive's plans: a pruned solve would
also change later steps (its solution is no warm start) and leave budget to others.

Also checks the bound: LB <= J for every usable candidate (a violation is printed and counted).

    .venv/bin/python bench/prune_potential.py [--field all] [--codegen on] [--json out.json]
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, replace

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np
from solve_time import FIELDS, VEHICLE, drive, parse, settings_from

from agv_core.planning import Planner
from agv_core.planning.bound import lower_bound, step_reach
from agv_core.planning.candidates import new_step
from agv_core.planning.footprint import footprint_circles
from agv_core.planning.halfplanes import rows_of


@dataclass(frozen=True)
class Record:
    """One candidate of one step, as the unpruned planner solved it."""

    lb: float
    lb_reach: float
    lb_jerk: float
    cost: float
    success: bool
    warm: bool
    iterations: int
    guess: str


def last_rows(sequence: list, origin: tuple[float, float], keep: int) -> np.ndarray | None:
    """Unit-normal rows of the sequence's last kept sub-region in the frame at ``origin``."""
    try:
        rows = rows_of(list(sequence)[:keep][-1])
    except (ValueError, IndexError):
        return None
    rows[:, 2] -= rows[:, 0] * origin[0] + rows[:, 1] * origin[1]
    return rows


class Recorder:
    """Wraps a planner: the bound of every sequence before the step, the warm flags of its jobs."""

    def __init__(self, planner: Planner) -> None:
        self.planner = planner
        self.steps: list[list[Record]] = []
        self._warm: list[list[bool]] = []
        self._run = planner.executor.run
        planner.executor.run = self._record_run
        self._plan = planner.plan
        planner.plan = self._record_plan

    def _record_run(self, jobs, budget):
        self._warm.append([job.key.warm for job in jobs])
        return self._run(jobs, budget)

    def _record_plan(self, state, sequences, goal, safe_region=None, labels=None, **kw):
        p, s = self.planner, self.planner.settings
        step = new_step(s, p.vehicle, state, goal, s.t_exec, p._stop_decel, warm=None)
        circles = footprint_circles(s, p.vehicle)
        offset = circles.offsets[0] if circles is not None else 0.0
        reach = step_reach(s, p.vehicle, step.xi0)
        bounds = []
        for seq in sequences:
            rows = last_rows(seq, step.origin, s.max_phases)
            if rows is None:
                bounds.append((-math.inf, -math.inf, -math.inf))
                continue
            args = (s, step.xi0, step.goal, step.T_p_min, rows)
            bounds.append(
                (
                    lower_bound(*args, None, offset),
                    lower_bound(*args, reach, offset, jerk=False),
                    lower_bound(*args, reach, offset),
                )
            )
        self._warm = []
        plan = self._plan(state, sequences, goal, safe_region, labels, **kw)
        warm = iter(self._warm[0] if self._warm else [])
        records = []
        for (lb, lb_reach, lb_jerk), c in zip(bounds, plan.candidates, strict=True):
            posed = c.status != "Error: sequence not posable"
            w = next(warm) if posed else False
            records.append(
                Record(lb, lb_reach, lb_jerk, c.cost, c.success, w, c.iterations, c.initial_guess)
            )
        self.steps.append(records)
        return plan


def order(lbs: list[float], records: list[Record]) -> list[int]:
    """The pruning comparator's order: warm-started first, then by ascending LB."""
    return sorted(range(len(records)), key=lambda i: (not records[i].warm, lbs[i], i))


def replay(records: list[Record], round_size: int, bound: str = "lb") -> set[int]:
    """Indices pruned when solving in ``order`` in rounds of ``round_size``, the bound checked
    against the best usable J of the earlier rounds."""
    lbs = [getattr(r, bound) for r in records]
    by = [getattr(r, "lb_reach" if bound == "lb_jerk" else bound) for r in records]
    seq, pruned, best = order(by, records), set(), math.inf
    for start in range(0, len(seq), round_size):
        batch = [i for i in seq[start : start + round_size] if not lbs[i] > best]
        pruned |= set(seq[start : start + round_size]) - set(batch)
        for i in batch:
            if records[i].success and math.isfinite(records[i].cost):
                best = min(best, records[i].cost)
    return pruned


BOUNDS = {
    "lb": "sub-region and range",
    "lb_reach": "with the reach",
    "lb_jerk": "with the reach and the jerk",
}
ORDERS = {"serial": 1, "rounds of 2": 2}


def pruning(steps: list[list[Record]], keep: np.ndarray, size: int, bound: str) -> dict:
    """Cold solves and iterations of the steps ``keep`` and how many of them replay prunes."""
    cold_it = cold_n = pruned_it = pruned_n = 0
    after = []
    for k in np.flatnonzero(keep):
        s = steps[k]
        cut = replay(s, size, bound)
        cold = [i for i, r in enumerate(s) if not r.warm and r.guess != "none"]
        cold_it += sum(s[i].iterations for i in cold)
        cold_n += len(cold)
        pruned_it += sum(s[i].iterations for i in cold if i in cut)
        pruned_n += sum(1 for i in cold if i in cut)
        after.append(sum(r.iterations for i, r in enumerate(s) if i not in cut))
    return {
        "steps": int(np.sum(keep)),
        "cold_solves": cold_n,
        "cold_solves_pruned": pruned_n,
        "cold_iterations": cold_it,
        "cold_iterations_pruned": pruned_it,
        "share_pruned": pruned_it / max(cold_it, 1),
        "step_iterations_after_p95_max": [float(np.percentile(after, 95)), int(max(after))],
    }


def analyse(steps: list[list[Record]]) -> dict:
    iters = np.array([sum(r.iterations for r in s) for s in steps])
    long_cut = float(np.percentile(iters, 90))
    out = {
        "steps": len(steps),
        "step_iterations_p95_max": [float(np.percentile(iters, 95)), int(iters.max())],
        "long_step_iterations_from": long_cut,
    }
    for bound in BOUNDS:
        usable = [r for s in steps for r in s if r.success and math.isfinite(getattr(r, bound))]
        gaps = [r.cost - getattr(r, bound) for r in usable]
        out[bound] = {
            "violations": int(sum(g < -1e-9 for g in gaps)),
            "gap_p50_p95": [float(np.percentile(gaps, q)) for q in (50, 95)],
        }
        for name, size in ORDERS.items():
            for subset, keep in (("all", iters >= 0), ("longest 10 %", iters >= long_cut)):
                out[bound][f"{name}, {subset}"] = pruning(steps, keep, size, bound)
    return out


def print_result(result: dict) -> None:
    print(f"{result['steps']} steps; step iterations p95 / max {result['step_iterations_p95_max']}"
          f"; longest 10 %: from {result['long_step_iterations_from']:.0f} iterations")  # fmt: skip
    header = ("| bound | order, steps | steps | cold solves | pruned | cold iterations | pruned "
              "| share | step iterations after, p95 / max |")  # fmt: skip
    print(header)
    print("|---" * 9 + "|")
    for bound, label in BOUNDS.items():
        b = result[bound]
        print(
            f"{label}: usable J < LB {b['violations']} times; J - LB p50 / p95 "
            + " / ".join(f"{g:.3f}" for g in b["gap_p50_p95"])
        )
        for key, r in b.items():
            if not isinstance(r, dict):
                continue
            after = " / ".join(f"{v:.0f}" for v in r["step_iterations_after_p95_max"])
            print(
                f"| {label} | {key} | {r['steps']} | {r['cold_solves']} | "
                f"{r['cold_solves_pruned']} | {r['cold_iterations']} | "
                f"{r['cold_iterations_pruned']} | {r['share_pruned']:.2f} | {after} |"
            )


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)
    settings = replace(settings_from(args), prune=False)  # the drive solves every candidate
    planner = Planner(settings, VEHICLE, symbolic=args.symbolic)
    recorder = Recorder(planner)
    planner.warm_up()
    names = list(FIELDS) if args.field == "all" else [args.field]
    for name in names:
        drive(planner, FIELDS[name](), args.steps, args.seed)
    result = analyse(recorder.steps)
    print_result(result)
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
