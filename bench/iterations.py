"""IPOPT options against the planner's own: iterations per OCP and per step, on the same OCPs.

``bench/solve_time.py``'s drive (default: all three fields) is run once with the planner's
settings, keeping every solve it ran (solver key, arguments, the kind of initial guess and the
step it belongs to). Each configuration below then solves every one of those OCPs with its own
IPOPT options (cold, warm, and for the cold solves that start from a previous solution, the
"guess" options), the configurations taking turns from one OCP to the next so that a change of
the machine's load hits all alike. Iteration counts do not depend on the load; times do.

Prints, per configuration: iterations per OCP (median, p95, max), iterations per step (all its
solves), the converged share, time per iteration, the cost against the reference configuration
where both converged, and the ratios reference / this (iterations, step p95 and max in
iterations, total time). ``--drives`` also runs the drive itself under each configuration (its
own plans, so its own OCPs) and prints the same step statistics with the step wall time,
fallbacks and usable share; ``--closed-loop`` runs paper_s1 and paper_s2 in both modes (plant,
LIDAR, planner) and prints outcome, time to goal, fallbacks, lowest speed and iterations.
``--ideal-guess`` solves every cold OCP once more from its own optimum (the best initial guess
there can be) and prints the iterations left; ``--no-pairs`` skips the same-OCP comparison;
the other options are ``solve_time.py``'s.

    .venv/bin/python bench/iterations.py [--configs planner,termination] [--repeats 2] \
        [--drives] [--closed-loop] [--codegen on] [--field all] [--seed 1] [--out out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")  # before casadi loads its BLAS

import numpy as np
from solve_time import FIELDS, ROOT, VEHICLE, drive, parse, settings_from, summarise

import agv_core.planning.candidates as candidates
from agv_core.planning import Planner, PlannerSettings
from agv_core.planning.candidates import SUCCESS_STATUSES
from agv_core.planning.executor import SKIPPED, SerialExecutor, SolveJob
from agv_core.sim.closed_loop import Simulation
from agv_core.sim.scenario import load

Options = dict[str, object]


@dataclass(frozen=True)
class Config:
    """IPOPT options added to the planner's: to cold solves, to warm-started ones, and to
    the cold solves whose guess is a previous solution (shifted or rephased)."""

    cold: Options = field(default_factory=dict)
    warm: Options = field(default_factory=dict)
    guess: Options = field(default_factory=dict)

    def options(self, base: tuple[tuple[str, object], ...], kind: str) -> tuple:
        extra = {"warm": self.warm, "guess": {**self.cold, **self.guess}}.get(kind, self.cold)
        return tuple({**dict(base), **extra}.items())


WARM_PUSH = ("warm_start_bound_push", "warm_start_slack_bound_push", "warm_start_mult_bound_push")
LOOSE = {"tol": 1e-3, "compl_inf_tol": 1e-3}
TERMINATION = LOOSE | {"barrier_tol_factor": 100.0}
NEVER = {"mu_strategy": "adaptive", "adaptive_mu_globalization": "never-monotone-mode"}


def both(options: Options) -> Config:
    """The same options for cold and warm-started solves."""
    return Config(cold=options, warm=options)


CONFIGS: dict[str, Config] = {
    "planner": Config(),
    # the warm start of the executed plan
    "mu-warm-1e-4": Config(warm={"mu_init": 1e-4}),
    "mu-warm-1e-6": Config(warm={"mu_init": 1e-6}),
    "push-warm-1e-9": Config(warm=dict.fromkeys(WARM_PUSH, 1e-9)),
    "push-warm-1e-3": Config(warm=dict.fromkeys(WARM_PUSH, 1e-3)),
    # cold solves from a previous solution, and every cold solve
    "guess-mu-1e-2": Config(guess={"mu_init": 1e-2}),
    "guess-mu-1e-3": Config(guess={"mu_init": 1e-3}),
    "guess-mu-1e-2-push": Config(guess={"mu_init": 1e-2, "bound_push": 1e-3, "bound_frac": 1e-3}),
    "guess-mu-1e-3-push": Config(guess={"mu_init": 1e-3, "bound_push": 1e-4, "bound_frac": 1e-4}),
    "cold-mu-1e-2": Config(cold={"mu_init": 1e-2}),
    "cold-mu-1e-3": Config(cold={"mu_init": 1e-3}),
    "push-cold-1e-3": Config(cold={"bound_push": 1e-3, "bound_frac": 1e-3}),
    "push-cold-1e-4": Config(cold={"bound_push": 1e-4, "bound_frac": 1e-4}),
    "ls-duals": Config(cold={"least_square_init_duals": "yes"}),
    # the barrier parameter's strategy
    "adaptive": both({"mu_strategy": "adaptive"}),
    "adaptive-cold": Config(cold={"mu_strategy": "adaptive"}),
    "adaptive-mu-1e-2": Config(cold={"mu_strategy": "adaptive", "mu_init": 1e-2}),
    "adaptive-probing": Config(cold={"mu_strategy": "adaptive", "mu_oracle": "probing"}),
    "adaptive-loqo": Config(cold={"mu_strategy": "adaptive", "mu_oracle": "loqo"}),
    "adaptive-kkt": Config(
        cold={"mu_strategy": "adaptive", "adaptive_mu_globalization": "kkt-error"}
    ),
    "adaptive-never": Config(cold=NEVER),
    "loqo-never": Config(cold=NEVER | {"mu_oracle": "loqo"}),
    "never-qf-3": Config(cold=NEVER | {"quality_function_max_section_steps": 3}),
    "mehrotra": both({"mu_strategy": "adaptive", "mehrotra_algorithm": "yes"}),
    "barrier-tol-30": Config(cold={"barrier_tol_factor": 30.0}),
    "barrier-tol-100": both({"barrier_tol_factor": 100.0}),
    "mu-decrease-0.05": Config(cold={"mu_linear_decrease_factor": 0.05}),
    # termination
    "tol-1e-3": both({"tol": 1e-3}),
    "compl-1e-3": both({"compl_inf_tol": 1e-3}),
    "loose": both(LOOSE),
    "loose-constr-1e-3": both(LOOSE | {"constr_viol_tol": 1e-3}),
    "acceptable-3": both({"acceptable_iter": 3}),
    "acceptable-1e-3x2": both({"acceptable_tol": 1e-3, "acceptable_iter": 2}),
    "never-loose": Config(cold=NEVER | LOOSE, warm=LOOSE),
    "termination": both(TERMINATION),
    "termination-cold": Config(cold=TERMINATION),
    "termination-barrier-300": both(LOOSE | {"barrier_tol_factor": 300.0}),
    "termination-barrier-1000": both(LOOSE | {"barrier_tol_factor": 1000.0}),
    "termination-decrease-0.1": both(TERMINATION | {"mu_linear_decrease_factor": 0.1}),
    # scaling, bounds, steps
    "no-scaling": both({"nlp_scaling_method": "none"}),
    "scaling-max-10": both({"nlp_scaling_max_gradient": 10.0}),
    "obj-scale-10": Config(cold={"obj_scaling_factor": 10.0}),
    "obj-scale-100": Config(cold={"obj_scaling_factor": 100.0}),
    "bound-relax-0": both({"bound_relax_factor": 0.0}),
    "bound-relax-1e-6": both({"bound_relax_factor": 1e-6}),
    "alpha-y-full": Config(cold={"alpha_for_y": "full"}),
    "alpha-y-min-dual": Config(cold={"alpha_for_y": "min-dual-infeas"}),
    "kappa-d-0": Config(cold={"kappa_d": 0.0}),
}
REFERENCE = "planner"


@dataclass(frozen=True)
class Recorded:
    """One solve of the reference drive: its job, guess kind ("warm", "guess", "polyline")
    and the step it belongs to."""

    job: SolveJob
    kind: str
    step: int


class RecordingExecutor(SerialExecutor):
    """Solves like ``SerialExecutor`` and keeps every job that was not skipped."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.recorded: list[Recorded] = []
        self.kinds: dict[int, str] = {}
        self.step = 0

    def run(self, jobs, budget):
        results = super().run(jobs, budget)
        for job, result in zip(jobs, results, strict=True):
            if result.status != SKIPPED:
                kind = self.kinds.get(id(job), "polyline")
                kind = "warm" if job.key.warm else kind
                self.recorded.append(Recorded(job, kind, self.step))
        return results


@contextmanager
def guess_kinds(executor: RecordingExecutor) -> Iterator[None]:
    """Tell the executor the guess kind of every job ``candidates.pose`` makes."""
    original = candidates.pose

    def pose(*args, **kwargs):
        job, posed = original(*args, **kwargs)
        executor.kinds[id(job)] = "guess" if posed.guess in ("shifted", "rephased") else "polyline"
        return job, posed

    candidates.pose = pose
    try:
        yield
    finally:
        candidates.pose = original


def fields_of(args: argparse.Namespace) -> list[str]:
    return list(FIELDS) if args.field == "all" else [args.field]


def record(settings: PlannerSettings, args: argparse.Namespace) -> tuple[Planner, list[Recorded]]:
    """The reference drive's solves (every field in turn; steps numbered across fields)."""
    planner = Planner(settings, VEHICLE)
    executor = RecordingExecutor(planner.cache)
    planner = Planner(settings, VEHICLE, cache=planner.cache, executor=executor)

    def next_step(state, plan) -> None:
        executor.step += 1

    with guess_kinds(executor):
        for name in fields_of(args):
            drive(planner, FIELDS[name](), args.steps, args.seed, next_step)
    return planner, executor.recorded


def solve(planner: Planner, rec: Recorded, config: Config) -> dict:
    key = replace(rec.job.key, ipopt=config.options(rec.job.key.ipopt, rec.kind))
    nlpsol = planner.cache.solver(key)
    t0 = time.perf_counter()
    out = nlpsol(**rec.job.args)
    elapsed = time.perf_counter() - t0
    stats = nlpsol.stats()
    return {
        "time_s": elapsed,
        "iterations": int(stats["iter_count"]),
        "status": str(stats["return_status"]),
        "converged": str(stats["return_status"]) in SUCCESS_STATUSES,
        "f": float(np.asarray(out["f"]).ravel()[0]),
    }


def pairs(
    planner: Planner, recorded: list[Recorded], names: list[str], repeats: int
) -> dict[str, list[list[dict]]]:
    """Every recorded OCP solved by every configuration, the order rotating per OCP."""
    for rec in recorded:  # builds outside the timing
        for name in names:
            planner.cache.solver(
                replace(rec.job.key, ipopt=CONFIGS[name].options(rec.job.key.ipopt, rec.kind))
            )
    runs: dict[str, list[list[dict]]] = {n: [] for n in names}
    for _ in range(repeats):
        rows: dict[str, list[dict]] = {n: [] for n in names}
        for i, rec in enumerate(recorded):
            shift = i % len(names)
            for name in names[shift:] + names[:shift]:
                rows[name].append(solve(planner, rec, CONFIGS[name]))
        for n in names:
            runs[n].append(rows[n])
    return runs


def q(values: list[float], p: float) -> float:
    return float(np.percentile(values, p)) if values else float("nan")


def pair_row(recorded: list[Recorded], rows: list[list[dict]], ref: list[dict]) -> dict:
    first = rows[0]  # iterations and optima repeat exactly
    iters = [r["iterations"] for r in first]
    steps: dict[int, int] = {}
    for rec, r in zip(recorded, first, strict=True):
        steps[rec.step] = steps.get(rec.step, 0) + r["iterations"]
    per_step = list(steps.values())
    total = statistics.median(sum(r["time_s"] for r in rs) for rs in rows)
    both = [(a, b) for a, b in zip(ref, first, strict=True) if a["converged"] and b["converged"]]
    rel = [(b["f"] - a["f"]) / max(abs(a["f"]), 1e-9) for a, b in both]
    kinds = {}
    for kind in ("warm", "guess", "polyline"):
        k_iters = [r["iterations"] for rec, r in zip(recorded, first, strict=True)
                   if rec.kind == kind]  # fmt: skip
        kinds[kind] = statistics.median(k_iters) if k_iters else float("nan")
    return {
        "ocps": len(first),
        "iter_p50": q(iters, 50),
        "iter_p95": q(iters, 95),
        "iter_max": max(iters),
        "iterations": sum(iters),
        "step_iter_p50": q(per_step, 50),
        "step_iter_p95": q(per_step, 95),
        "step_iter_max": max(per_step),
        "converged_share": float(np.mean([r["converged"] for r in first])),
        "ms_per_iteration": 1000 * total / max(sum(iters), 1),
        "total_s": total,
        "cost_rel_median": statistics.median(rel) if rel else float("nan"),
        "cost_higher_1e-3": sum(r > 1e-3 for r in rel),
        "cost_lower_1e-3": sum(r < -1e-3 for r in rel),
        "both_converged": len(both),
        "median_by_kind": kinds,
    }


def print_pairs(table: dict[str, dict], recorded: list[Recorded], repeats: int) -> None:
    counts = {k: sum(r.kind == k for r in recorded) for k in ("warm", "guess", "polyline")}
    print(f"same OCPs: {len(recorded)} solves of the reference drive {counts}, {repeats} "
          f"repeat(s), configurations alternating per OCP\n")  # fmt: skip
    print("| configuration | iterations per OCP p50 / p95 / max | per step p50 / p95 / max | "
          "median warm / guess / polyline | converged | ms/iteration | cost vs reference: "
          "median, higher / lower by > 1e-3 | iterations ratio | step p95 ratio | "
          "step max ratio | time ratio |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    ref = table[REFERENCE]
    for name, row in table.items():
        k = row["median_by_kind"]
        print(
            f"| {name} | {row['iter_p50']:.0f} / {row['iter_p95']:.0f} / {row['iter_max']} | "
            f"{row['step_iter_p50']:.0f} / {row['step_iter_p95']:.0f} / {row['step_iter_max']} | "
            f"{k['warm']:.0f} / {k['guess']:.0f} / {k['polyline']:.0f} | "
            f"{row['converged_share']:.3f} | {row['ms_per_iteration']:.2f} | "
            f"{row['cost_rel_median']:+.1e}, {row['cost_higher_1e-3']} / "
            f"{row['cost_lower_1e-3']} of {row['both_converged']} | "
            f"{ref['iterations'] / row['iterations']:.2f} | "
            f"{ref['step_iter_p95'] / row['step_iter_p95']:.2f} | "
            f"{ref['step_iter_max'] / row['step_iter_max']:.2f} | "
            f"{ref['total_s'] / row['total_s']:.2f} |"
        )


def drive_row(settings: PlannerSettings, config: Config, args: argparse.Namespace) -> dict:
    """The drive under this configuration's cold and warm options (its guess options need
    a third solver per shape, which the planner does not have: not applied here)."""
    planner = Planner(configured(settings, config), VEHICLE)
    planner.warm_up()
    plans = [p for name in fields_of(args) for p in drive(planner, FIELDS[name](), args.steps,
                                                          args.seed)]  # fmt: skip
    summary = summarise(plans)
    per_step = [sum(c.iterations for c in p.candidates) for p in plans]
    return summary | {
        "step_iter_p50": q(per_step, 50),
        "step_iter_p95": q(per_step, 95),
        "step_iter_max": max(per_step),
    }


def print_drives(table: dict[str, dict]) -> None:
    print("\ndrives: each configuration's own drive\n")
    print("| configuration | steps / OCPs | iterations per OCP p50 / p95 / max | per step "
          "p50 / p95 / max | converged | usable | fallbacks | step p95 / max s | "
          "ms/iteration |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for name, s in table.items():
        print(
            f"| {name} | {s['steps']} / {s['ocps']} | {s['iter_p50']:.0f} / "
            f"{s['iter_p95']:.0f} / {s['iter_max']} | {s['step_iter_p50']:.0f} / "
            f"{s['step_iter_p95']:.0f} / {s['step_iter_max']} | {s['converged_share']:.3f} | "
            f"{s['usable_share']:.3f} | {s['fallbacks']} | {s['step_p95_s']:.3f} / "
            f"{s['step_max_s']:.3f} | {s['ms_per_iteration']:.2f} |"
        )


def ideal_guess(planner: Planner, recorded: list[Recorded]) -> dict[str, dict]:
    """Every cold solve once more from its own optimum (primal only, as a cold guess is):
    how many iterations a perfect initial guess would leave, at mu_init 0.1 and 1e-3."""
    rows: dict[str, dict[str, list[int]]] = {}
    for rec in recorded:
        if rec.kind == "warm":
            continue
        nlpsol = planner.cache.solver(rec.job.key)
        out = nlpsol(**rec.job.args)
        found = {"from its guess": int(nlpsol.stats()["iter_count"])}
        args = rec.job.args | {"x0": np.asarray(out["x"]).ravel()}
        for label, extra in (("from its optimum", {}), ("from its optimum, mu_init 1e-3",
                                                        {"mu_init": 1e-3})):  # fmt: skip
            key = replace(rec.job.key, ipopt=tuple({**dict(rec.job.key.ipopt), **extra}.items()))
            nlpsol = planner.cache.solver(key)
            nlpsol(**args)
            found[label] = int(nlpsol.stats()["iter_count"])
        kind = rows.setdefault(rec.kind, {})
        for label, n in found.items():
            kind.setdefault(label, []).append(n)
    return rows


def print_ideal(rows: dict[str, dict[str, list[int]]]) -> None:
    print("\ncold solves from their own optimum (iterations median / p95)\n")
    labels = ("from its guess", "from its optimum", "from its optimum, mu_init 1e-3")
    print("| guess | OCPs | " + " | ".join(labels) + " |")
    print("|---|---|---|---|---|")
    for kind, found in rows.items():
        cells = [f"{q(found[k], 50):.0f} / {q(found[k], 95):.0f}" for k in labels]
        print(f"| {kind} | {len(found[labels[0]])} | " + " | ".join(cells) + " |")


def configured(settings: PlannerSettings, config: Config) -> PlannerSettings:
    """``settings`` with this configuration's cold and warm options."""
    return replace(
        settings,
        ipopt=config.options(settings.ipopt, "polyline"),
        ipopt_warm=tuple({**dict(settings.ipopt_warm), **config.warm}.items()),
    )


def closed_loop_row(settings: PlannerSettings, config: Config, scenario: str, mode: str) -> dict:
    """One closed-loop run (14-DoF plant, LIDAR, planner) of a shipped scenario."""
    sc = load(ROOT / "assets" / "scenarios" / f"{scenario}.toml")
    sim = Simulation(sc, mode, planner_settings=configured(settings, config))
    summary = sim.run()
    per_step = [r.iterations for r in sim.trace.replans]
    keys = ("outcome", "time_to_goal_s", "fallbacks", "min_speed_mps", "replans")
    return {k: summary[k] for k in keys} | {
        "step_iter_p95": q(per_step, 95),
        "step_iter_max": max(per_step),
        "iterations": sum(per_step),
    }


def print_closed_loop(table: dict[str, dict[str, dict]]) -> None:
    print("\nclosed loop: each configuration on the paper's scenarios\n")
    print("| configuration | run | outcome | time to goal s | fallbacks | lowest speed m/s | "
          "replans | iterations per step p95 / max | iterations |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for name, runs in table.items():
        for run, r in runs.items():
            goal = "-" if r["time_to_goal_s"] is None else f"{r['time_to_goal_s']:.2f}"
            print(f"| {name} | {run} | {r['outcome']} | {goal} | {r['fallbacks']} | "
                  f"{r['min_speed_mps']:.1f} | {r['replans']} | {r['step_iter_p95']:.0f} / "
                  f"{r['step_iter_max']} | {r['iterations']} |")  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configs", default=",".join(CONFIGS), help="comma-separated names")
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--drives", action="store_true", help="also each configuration's drive")
    parser.add_argument(
        "--closed-loop", action="store_true", help="also paper_s1 and paper_s2, both modes"
    )
    parser.add_argument(
        "--ideal-guess", action="store_true", help="cold solves again from their own optimum"
    )
    parser.add_argument("--no-pairs", action="store_true", help="only the drives")
    parser.add_argument("--out", type=Path, help="JSON with the tables")
    known, rest = parser.parse_known_args(argv)
    args = parse(rest)
    names = [REFERENCE] + [n for n in known.configs.split(",") if n and n != REFERENCE]
    unknown = [n for n in names if n not in CONFIGS]
    if unknown:
        parser.error(f"unknown configurations {unknown}; known: {', '.join(CONFIGS)}")
    settings = settings_from(args)
    load_start = os.getloadavg()[0]
    out: dict[str, dict] = {}
    if known.ideal_guess:
        planner, recorded = record(settings, args)
        out["ideal_guess"] = ideal_guess(planner, recorded)
        print_ideal(out["ideal_guess"])
    if not known.no_pairs:
        planner, recorded = record(settings, args)
        runs = pairs(planner, recorded, names, known.repeats)
        ref = runs[REFERENCE][0]
        out["pairs"] = {n: pair_row(recorded, runs[n], ref) for n in names}
        print_pairs(out["pairs"], recorded, known.repeats)
    if known.drives:
        out["drives"] = {n: drive_row(settings, CONFIGS[n], args) for n in names}
        print_drives(out["drives"])
    if known.closed_loop:
        runs = [(sc, mode) for sc in ("paper_s1", "paper_s2") for mode in ("variable", "constant")]
        out["closed_loop"] = {
            n: {
                f"{sc} {mode}": closed_loop_row(settings, CONFIGS[n], sc, mode) for sc, mode in runs
            }
            for n in names
        }
        print_closed_loop(out["closed_loop"])
    print(f"\nload average {load_start:.1f} at the start, {os.getloadavg()[0]:.1f} at the end",
          file=sys.stderr)  # fmt: skip
    if known.out:
        known.out.write_text(json.dumps(out, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
