"""The work budget's weights: how long an IPOPT solve takes against its iterations and NLP size.

1. Fit: runs the closed loop on shipped scenarios in both modes with the caps lifted (every solve
   runs until it converges or reaches IPOPT's max_iter), records each solve's wall time, IPOPT
   iterations k and NLP variables n, and fits t = c0 + k (a + b n) by least squares on the
   relative error. Prints the fit next to the weights in ``agv_core/planning/budget.py`` and,
   per OCP shape, the measured and modelled time per iteration and the iterations the default
   caps allow.
2. Compare (unless ``--no-compare``): runs every scenario and mode with the default caps under
   the work and under the wall budget and prints outcome, time to goal, fallbacks, capped and
   skipped solves, and step wall time and work (p95, max).

Run it on an otherwise idle machine; the weights are only as good as the machine is quiet.

    .venv/bin/python bench/budget_calibration.py [--scenarios paper_s1,paper_s2] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
from collections import defaultdict
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")  # before casadi loads its BLAS

import numpy as np

from agv_core.planning import PlannerSettings
from agv_core.planning import budget as shipped
from agv_core.planning.candidates import CAP_STATUSES
from agv_core.planning.executor import SKIPPED
from agv_core.sim.closed_loop import Frame, Simulation
from agv_core.sim.scenario import load

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = "paper_s1,paper_s2,slalom,offset_wall,narrow_gap"
MODES = ("variable", "constant")
LIFTED = {"solve_time_cap": 30.0, "warm_solve_time_cap": 30.0, "step_time_cap": 120.0}


def frames(sim: Simulation):
    while sim.outcome == "running":
        yield sim.cycle()


def solves(frame: Frame):
    """(phases, intervals, degree, variables, iterations, wall s) of each solve of a replan."""
    for c in frame.plan.candidates:
        if c.solution is not None and c.iterations > 0:
            s = c.solution.shape
            yield (s.n_phases, s.intervals, s.degree, s.n_variables, c.iterations, c.solve_time_s)


def record(names: list[str]) -> np.ndarray:
    rows = []
    for name in names:
        scenario = load(ROOT / "assets" / "scenarios" / f"{name}.toml").with_planner(
            budget="wall", **LIFTED
        )
        for mode in MODES:
            for frame in frames(Simulation(scenario, mode)):
                rows.extend(solves(frame))
    return np.array(rows, float)


def fit(data: np.ndarray) -> np.ndarray:
    """c0, a, b of t = c0 + k (a + b n), least squares on t's relative error."""
    n, k, t = data[:, 3], data[:, 4], data[:, 5]
    features = np.column_stack((np.ones_like(k), k, k * n)) / t[:, None]
    return np.linalg.lstsq(features, np.ones_like(t), rcond=None)[0]


def model(c: np.ndarray, n: np.ndarray, k: np.ndarray) -> np.ndarray:
    return c[0] + k * (c[1] + c[2] * n)


def print_fit(data: np.ndarray, c: np.ndarray) -> dict:
    ship = np.array(
        [shipped.SOLVE_OVERHEAD_S, shipped.ITERATION_BASE_S, shipped.ITERATION_PER_VARIABLE_S]
    )
    n, k, t = data[:, 3], data[:, 4], data[:, 5]
    print(f"== fit over {len(data)} solves: t = c0 + k (a + b n)")
    print(f"{'':10s}{'c0 [ms]':>10s}{'a [ms]':>10s}{'b [us]':>10s}{'t/model p5':>12s}"
          f"{'p50':>7s}{'p95':>7s}")  # fmt: skip
    for label, w in (("fitted", c), ("shipped", ship)):
        ratio = t / model(w, n, k)
        q = np.percentile(ratio, [5, 50, 95])
        print(f"{label:10s}{w[0] * 1e3:10.2f}{w[1] * 1e3:10.3f}{w[2] * 1e6:10.2f}"
              f"{q[0]:12.2f}{q[1]:7.2f}{q[2]:7.2f}")  # fmt: skip
    return {"fitted": c.tolist(), "shipped": ship.tolist()}


def print_shapes(data: np.ndarray) -> None:
    defaults = PlannerSettings()
    groups: dict[tuple, list] = defaultdict(list)
    for row in data:
        groups[tuple(int(v) for v in row[:4])].append(row)
    print("\n== per shape (shipped weights); max_iter that the default cold / warm caps allow")
    print(f"{'phases x iv x deg':>18s}{'vars':>6s}{'solves':>8s}{'iter p50':>10s}"
          f"{'ms/iter':>9s}{'model':>7s}{'cold':>6s}{'warm':>6s}")  # fmt: skip
    for key in sorted(groups):
        rows = np.array(groups[key])
        k, t = rows[:, 4], rows[:, 5]
        measured = (t.sum() - len(t) * shipped.SOLVE_OVERHEAD_S) / k.sum() * 1e3
        n = key[3]
        cold = shipped.iterations_within(n, defaults.solve_time_cap)
        warm = shipped.iterations_within(n, defaults.warm_solve_time_cap)
        label = f"{key[0]} x {key[1]} x {key[2]}"
        print(f"{label:>18s}{n:6d}{len(rows):8d}{np.median(k):10.0f}{measured:9.2f}"
              f"{shipped.iteration_cost(n) * 1e3:7.2f}{cold:6d}{warm:6d}")  # fmt: skip


def compare(names: list[str]) -> list[dict]:
    out = []
    print("\n== default caps: work budget against wall budget")
    print(f"{'scenario':12s}{'mode':>9s}{'budget':>7s}{'outcome':>10s}{'goal s':>8s}{'fallb.':>7s}"
          f"{'capped':>7s}{'skipped':>8s}{'step wall p95/max [s]':>23s}"
          f"{'step work p95/max [s]':>23s}")  # fmt: skip
    for name in names:
        scenario = load(ROOT / "assets" / "scenarios" / f"{name}.toml")
        for mode in MODES:
            for kind in ("work", "wall"):
                sim = Simulation(scenario.with_planner(budget=kind), mode)
                plans = [f.plan for f in frames(sim)]
                row = _row(name, mode, kind, sim, plans)
                out.append(row)
                goal = "-" if row["goal_s"] is None else f"{row['goal_s']:.2f}"
                print(f"{name:12s}{mode:>9s}{kind:>7s}{row['outcome']:>10s}{goal:>8s}"
                      f"{row['fallbacks']:7d}{row['capped']:7d}{row['skipped']:8d}"
                      f"{row['wall_p95']:13.3f} /{row['wall_max']:6.3f}"
                      f"{row['work_p95']:15.3f} /{row['work_max']:6.3f}")  # fmt: skip
    return out


def _row(name: str, mode: str, kind: str, sim: Simulation, plans: list) -> dict:
    candidates = [c for p in plans for c in p.candidates]
    wall = [p.step_time_s for p in plans]
    work = [p.step_work_s for p in plans]
    return {
        "scenario": name,
        "mode": mode,
        "budget": kind,
        "outcome": sim.outcome,
        "goal_s": sim.time_to_goal,
        "fallbacks": sum(p.is_fallback for p in plans),
        "capped": sum(c.status in CAP_STATUSES for c in candidates),
        "skipped": sum(c.status == SKIPPED for c in candidates),
        "wall_p95": float(np.percentile(wall, 95)),
        "wall_max": max(wall),
        "work_p95": float(np.percentile(work, 95)),
        "work_max": max(work),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", default=SCENARIOS, help=f"default: {SCENARIOS}")
    parser.add_argument("--no-compare", action="store_true", help="only the fit")
    parser.add_argument("--json", type=Path, help="write the numbers here")
    args = parser.parse_args(argv)
    names = [s.strip() for s in args.scenarios.split(",")]
    data = record(names)
    result = print_fit(data, fit(data))
    print_shapes(data)
    if not args.no_compare:
        result["compare"] = compare(names)
    if args.json:
        args.json.write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
