"""Solve time of the planner along scripted drives through obstacle fields.

The drive is scripted, independent of the plant: after each step the truck is put where the
chosen plan says it is at t_exec, plus small noise standing in for plant mismatch, and the next
step replans from there (U, a_x, delta_f carried over from the plan, Eq. 3). Each step scans
the obstacles with the planar LIDAR (``agv_core.sensing``) and partitions the safe region with
the LIDAR data processor (``agv_core.regions.process``), exactly as the closed loop does. Fields:

- ``paper_s1``: the paper's scenario 1 (assets/scenarios/paper_s1.toml);
- ``gates``: four walls across the way, each with two 14 m gaps, scanned by the LIDAR;
- ``gates-hand``: the same walls with the sub-regions built by hand here (front box, one box
  per gap, the opening beyond), the regions package left out.

Prints, per replanning step (all candidates together) and per OCP, median / p95 / max solve
time (wall clock), the step's solver work (work seconds, docs/planner.md), IPOPT iteration
counts and the share of OCPs that converged. ``--budget wall`` caps the solves by wall time;
``--codegen on`` evaluates the NLP functions from compiled libraries (compiled before the drive
on a first run, then loaded from the cache; the warm-up time and the cache's size are printed);
``--workers N`` solves the candidates on N worker processes; ``--solver ipopt|fatrop`` names the
NLP solver (FATROP solves the same NLP stage by stage, ``agv_core.planning.stages``).
bench/levers.py compares these levers (docs/performance.md).
Targets (2-core machine): step p95 <= 0.25 s, no step over 0.5 s, converged share >= 0.99.
The authors' MATLAB planner took 0.70 s per OCP (docs/vehicle.md, "Parameters").

    .venv/bin/python bench/solve_time.py [--field all] [--json out.json] [--degree 15] ...
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")  # before casadi loads its BLAS

import numpy as np
from shapely.geometry import Polygon, box

from agv_core.codegen import cache_folder, cache_size
from agv_core.planning import (
    ConvexRegion,
    Goal,
    Plan,
    Planner,
    PlannerSettings,
    PlanningState,
    ProcessExecutor,
    union_test,
)
from agv_core.planning.footprint import FOOTPRINTS
from agv_core.planning.plan import PRUNED
from agv_core.planning.settings import SOLVERS, default_ipopt_options
from agv_core.regions import process
from agv_core.sensing.lidar import LidarParams, ObstacleSet, Scan, scan
from agv_core.sim.scenario import load
from agv_core.sim.truck import vehicle_region_settings
from agv_core.vehicle.params import VehicleParams

ROOT = Path(__file__).resolve().parents[1]
VEHICLE = VehicleParams()
REGIONS = vehicle_region_settings(VEHICLE)
GUESSES = ("shifted", "rephased", "polyline", "none")
NORTH = np.pi / 2

# The gate field: walls across x in [-45, 45] at these y (near face), with two gaps each.
HALF_WIDTH, THICKNESS, GAP, MARGIN = 45.0, 4.0, 14.0, 1.6
WALLS = ((110.0, (-18.0, 16.0)), (230.0, (-26.0, 8.0)), (350.0, (-4.0, 30.0)),
         (470.0, (-12.0, 20.0)))  # fmt: skip
GATES_START, GATES_GOAL = (0.0, 0.0, NORTH, 20.0), Goal(0.0, 600.0, approach_deg=90.0)

Sequences = tuple[list[list], list[tuple[int, ...]], Callable]


@dataclass(frozen=True)
class Field:
    name: str
    start: tuple[float, float, float, float]  # x, y, psi, U
    goal: Goal
    regions_at: Callable[[PlanningState], Sequences]
    scan_at: Callable[[PlanningState], Scan] | None = None  # the LIDAR fields' scan


def gate_polygons() -> list[Polygon]:
    polygons = []
    for y, gaps in WALLS:
        edges = [-HALF_WIDTH, *sorted(x for g in gaps for x in (g - GAP / 2, g + GAP / 2)),
                 HALF_WIDTH]  # fmt: skip
        for lo, hi in zip(edges[::2], edges[1::2], strict=True):
            polygons.append(box(lo, y, hi, y + THICKNESS))
    return polygons


def lidar_field(name: str, obstacles: list[Polygon], lidar: LidarParams, start, goal) -> Field:
    obstacle_set = ObstacleSet.from_polygons(obstacles)

    def scan_at(state: PlanningState) -> Scan:
        return scan((state.x, state.y, state.psi), obstacle_set, lidar)

    def regions_at(state: PlanningState) -> Sequences:
        region = process(
            scan_at(state),
            REGIONS,
            goal=(goal.x, goal.y),
            speed=max(state.U, 0.0),
            accel=state.a_x_carry,
        )
        sequences = [[region.sub_regions[i] for i in q.indices] for q in region.sequences]
        return sequences, [q.indices for q in region.sequences], union_test(region.sub_regions)

    return Field(name, start, goal, regions_at, scan_at)


def paper_s1() -> Field:
    sc = load(ROOT / "assets" / "scenarios" / "paper_s1.toml")
    start = (sc.start.x, sc.start.y, sc.start.psi, sc.start.speed)
    goal = sc.goal
    return lidar_field("paper_s1", list(sc.world().obstacles), sc.lidar, start, goal)


def gates() -> Field:
    return lidar_field("gates", gate_polygons(), LidarParams(), GATES_START, GATES_GOAL)


def hand_box(x_lo: float, x_hi: float, y_lo: float, y_hi: float, kind: str) -> ConvexRegion:
    rows = [(1, 0, x_hi), (-1, 0, -x_lo), (0, 1, y_hi), (0, -1, -y_lo)]
    return ConvexRegion.from_rows(rows, kind)


def reachable_x(state: PlanningState, y_target: float) -> tuple[float, float]:
    """Lateral interval reachable at y_target between the tightest left and right arcs.

    The hand-made stand-in for the processor's infeasible-opening test (turning radius
    max(L / tan(delta_max), U^2 / a_y,max)); an arc that turns away leaves its side open.
    """
    radius = VEHICLE.turning_radius(max(state.U, 1.0))
    ends = []
    for side in (1.0, -1.0):
        cx = state.x - side * radius * np.sin(state.psi)
        cy = state.y + side * radius * np.cos(state.psi)
        phi = np.arctan2(state.y - cy, state.x - cx) + side * np.linspace(0.0, np.pi / 2, 400)
        px, py = cx + radius * np.cos(phi), cy + radius * np.sin(phi)
        hit = np.flatnonzero(py >= y_target)
        ends.append(px[hit[0]] if len(hit) else -side * np.inf)
    return min(ends), max(ends)


def hand_regions(state: PlanningState, R: float = 100.0) -> Sequences:
    """Sub-region sequences of the gate field built by hand, cut at the range less the margin."""
    x, y, top = state.x, state.y, state.y + R - MARGIN
    walls = [(wy, g) for wy, g in WALLS if wy + THICKNESS + MARGIN > y]
    lat = (-HALF_WIDTH + MARGIN, HALF_WIDTH - MARGIN)
    if not walls or walls[0][0] - MARGIN > top - 5.0:
        sequences = [[hand_box(*lat, y - 5.0, top, "opening")]]
    else:
        wy, centres = walls[0]
        far = wy + THICKNESS + MARGIN
        gaps = [hand_box(g - GAP / 2 + MARGIN, g + GAP / 2 - MARGIN, wy - MARGIN - 8.0,
                         min(far + 8.0, top), "opening") for g in centres]  # fmt: skip
        tail = []
        if far + 5.0 < top:
            beyond_top = min(top, walls[1][0] - MARGIN) if len(walls) > 1 else top
            tail = [hand_box(*lat, far, beyond_top, "opening")]
        if y < wy - MARGIN:
            lo, hi = reachable_x(state, wy - MARGIN)
            reachable = [g for g in gaps if -g.C[1] <= hi and g.C[0] >= lo] or gaps
            front = hand_box(*lat, y - 5.0, wy - MARGIN, "triangle")
            sequences = [[front, gap, *tail] for gap in reachable]
        else:
            inside = [g for g in gaps if -g.C[1] - 1.0 <= x <= g.C[0] + 1.0]  # x <= C0, -x <= C1
            sequences = [[gap, *tail] for gap in (inside or gaps)]
    labels = [tuple(range(len(s))) for s in sequences]
    return sequences, labels, union_test([r for s in sequences for r in s], 0.3)


FIELDS = {
    "paper_s1": paper_s1,
    "gates": gates,
    "gates-hand": lambda: Field("gates-hand", GATES_START, GATES_GOAL, hand_regions),
}


def drive(
    planner: Planner,
    field: Field,
    steps: int,
    seed: int,
    on_step: Callable[[PlanningState, Plan], None] | None = None,
) -> list[Plan]:
    """Replan along the scripted drive; ``on_step(state, plan)`` sees every step."""
    rng = np.random.default_rng(seed)
    t_exec = planner.settings.t_exec
    state = PlanningState.first(*field.start)
    planner.reset()
    plans = []
    for _ in range(steps):
        sequences, labels, safe = field.regions_at(state)
        plan = planner.plan(state, sequences, field.goal, safe, labels)
        plans.append(plan)
        if on_step is not None:
            on_step(state, plan)
        noise = rng.normal(size=6) * np.array([0.05, 0.05, 0.003, 0.05, 0.03, 0.003])
        names = ("x", "y", "psi", "U", "V", "r")
        measured = [
            float(plan.trajectory.at(t_exec, k)) + n for k, n in zip(names, noise, strict=True)
        ]
        state = PlanningState.measured(*measured, plan)
        if np.hypot(state.x - field.goal.x, state.y - field.goal.y) < 15.0:
            break
    return plans


def percentile(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


def summarise(plans: list[Plan]) -> dict:
    steps = [p.step_time_s for p in plans]
    work = [p.step_work_s for p in plans]
    ocps = [c for p in plans for c in p.candidates if c.initial_guess != "none"]
    times = [c.solve_time_s for c in ocps]
    iters = [c.iterations for c in ocps]
    step_iters = [sum(c.iterations for c in p.candidates) for p in plans]
    cold = [sum(c.iterations > 0 and not c.warm_started for c in p.candidates) for p in plans]
    return {
        "steps": len(plans),
        "ocps": len(ocps),
        "step_p50_s": percentile(steps, 50),
        "step_p95_s": percentile(steps, 95),
        "step_max_s": max(steps),
        "step_work_p50_s": percentile(work, 50),
        "step_work_p95_s": percentile(work, 95),
        "step_work_max_s": max(work),
        "ocp_p50_s": percentile(times, 50),
        "ocp_p95_s": percentile(times, 95),
        "ocp_max_s": max(times),
        "iter_p50": percentile(iters, 50),
        "iter_p95": percentile(iters, 95),
        "iter_max": max(iters),
        "converged_share": float(np.mean([c.converged for c in ocps])),
        "usable_share": float(np.mean([c.success for c in ocps])),
        "ms_per_iteration": 1000 * sum(times) / max(sum(iters), 1),
        "iterations": int(sum(iters)),
        "fallbacks": sum(p.is_fallback for p in plans),
        "guesses": {k: sum(c.initial_guess == k for c in ocps) for k in GUESSES},
        "pruned": sum(c.status == PRUNED for p in plans for c in p.candidates),
        "step_iter_p95": percentile(step_iters, 95),
        "step_iter_max": max(step_iters),
        "cold_solves_p50": percentile(cold, 50),
        "cold_solves_p95": percentile(cold, 95),
        "cold_solves_max": max(cold),
        "cold_solves_mean": float(np.mean(cold)),
        "statuses": sorted({c.status for c in ocps}),
    }


def print_table(title: str, summary: dict) -> None:
    print(f"== {title}: {summary['steps']} steps, {summary['ocps']} OCPs, "
          f"{summary['fallbacks']} fallbacks; initial guesses {summary['guesses']}")  # fmt: skip
    print(f"{'':24s}{'median':>10s}{'p95':>10s}{'max':>10s}")
    rows = (("step (all candidates) s", "step"), ("step work s", "step_work"), ("per OCP s", "ocp"))
    for label, key in rows:
        row = [summary[f"{key}_{q}_s"] for q in ("p50", "p95", "max")]
        print(f"{label:24s}" + "".join(f"{v:10.3f}" for v in row))
    row = [summary[f"iter_{q}"] for q in ("p50", "p95", "max")]
    print(f"{'solver iterations':24s}" + "".join(f"{v:10.0f}" for v in row))
    shares = f"converged share {summary['converged_share']:.3f}, usable share "
    print(shares + f"{summary['usable_share']:.3f}, {summary['ms_per_iteration']:.2f} ms/iteration")
    print(f"iterations per step p95 / max {summary['step_iter_p95']:.0f} / "
          f"{summary['step_iter_max']}; cold solves per step p50 / p95 / max "
          f"{summary['cold_solves_p50']:.0f} / {summary['cold_solves_p95']:.0f} / "
          f"{summary['cold_solves_max']} (mean {summary['cold_solves_mean']:.2f}); "
          f"pruned {summary['pruned']}")  # fmt: skip


def settings_from(args: argparse.Namespace) -> PlannerSettings:
    ipopt = default_ipopt_options()
    names = ("tol", "acceptable_tol", "constr_viol_tol", "compl_inf_tol", "barrier_tol_factor",
             "mu_strategy")  # fmt: skip
    for key in names:
        if getattr(args, key) is not None:
            ipopt[key] = getattr(args, key)
    return PlannerSettings(
        mode=args.mode,
        degree=args.degree,
        intervals=args.intervals,
        coarse_speed=args.coarse_speed,
        coarse_intervals=args.coarse_intervals,
        coarse_degree=args.coarse_degree,
        max_total_nodes=args.max_total_nodes,
        warm_start=not args.cold,
        warm_start_duals=not args.no_duals,
        budget=args.budget,
        warm_solve_time_cap=args.warm_cap,
        solve_time_cap=args.cold_cap,
        ipopt=tuple(ipopt.items()),
        codegen=args.codegen,
        solver=args.solver,
        footprint=args.footprint,
        prune=args.prune == "on",
        prune_round=args.prune_round,
    )


def parse(argv: list[str] | None) -> argparse.Namespace:
    d = PlannerSettings()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--field", choices=(*FIELDS, "all"), default="all")
    parser.add_argument("--json", type=Path)
    parser.add_argument("--steps", type=int, default=120)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument(
        "--degree", type=int, default=d.degree, help="LGR points per interval below --coarse-speed"
    )
    parser.add_argument(
        "--intervals",
        type=int,
        default=d.intervals,
        help="hp intervals per phase below --coarse-speed",
    )
    parser.add_argument(
        "--coarse-speed",
        type=float,
        default=d.coarse_speed,
        help="initial speed from which the coarse mesh is used [m/s]",
    )
    parser.add_argument("--coarse-intervals", type=int, default=d.coarse_intervals)
    parser.add_argument("--coarse-degree", type=int, default=d.coarse_degree)
    parser.add_argument("--max-total-nodes", type=int, default=d.max_total_nodes)
    parser.add_argument("--mode", choices=("variable", "constant"), default="variable")
    parser.add_argument("--cold", action="store_true", help="no warm start")
    parser.add_argument("--no-duals", action="store_true", help="no IPOPT warm start")
    parser.add_argument("--symbolic", choices=("SX", "MX", "MX+expand"), default="SX")
    parser.add_argument("--workers", type=int, default=0, help="worker processes (0: serial)")
    parser.add_argument(
        "--codegen",
        choices=("off", "on"),
        default=d.codegen,
        help="compiled NLP functions (on: compiled before the drive, cached on disk)",
    )
    parser.add_argument("--solver", choices=SOLVERS, default="ipopt", help="NLP solver")
    parser.add_argument(
        "--footprint",
        choices=FOOTPRINTS,
        default=d.footprint,
        help="what the sub-regions keep: the front axle point or the body's circles",
    )
    parser.add_argument(
        "--prune",
        choices=("off", "on"),
        default="on" if d.prune else "off",
        help="skip candidates whose lower bound on J is above a solved one's J",
    )
    parser.add_argument(
        "--prune-round", type=int, default=d.prune_round, help="candidates per pruning round"
    )
    parser.add_argument(
        "--budget",
        choices=("work", "wall"),
        default=d.budget,
        help="what the caps count: IPOPT iterations (work, the default) or wall seconds",
    )
    parser.add_argument("--warm-cap", type=float, default=d.warm_solve_time_cap)
    parser.add_argument("--cold-cap", type=float, default=d.solve_time_cap)
    parser.add_argument("--tol", type=float)
    parser.add_argument("--acceptable-tol", type=float)
    parser.add_argument("--constr-viol-tol", type=float)
    parser.add_argument("--compl-inf-tol", type=float)
    parser.add_argument("--barrier-tol-factor", type=float)
    parser.add_argument("--mu-strategy", choices=("monotone", "adaptive"))
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)
    settings = settings_from(args)
    executor = ProcessExecutor(VEHICLE, args.workers) if args.workers else None
    planner = Planner(settings, VEHICLE, symbolic=args.symbolic, executor=executor)
    names = list(FIELDS) if args.field == "all" else [args.field]
    try:
        t0 = time.perf_counter()
        planner.warm_up()
        warm_up_s = time.perf_counter() - t0
        plans = {name: drive(planner, FIELDS[name](), args.steps, args.seed) for name in names}
    finally:
        if executor is not None:
            executor.close()
    for name, field_plans in plans.items():
        if len(names) > 1:
            print_table(name, summarise(field_plans))
    summary = summarise([p for field_plans in plans.values() for p in field_plans])
    print_table(" + ".join(names), summary)
    n_libraries, n_bytes = cache_size()
    print(f"warm-up (solver builds, with --codegen on the compiles) {warm_up_s:.1f} s")
    print(f"compiled-library cache {cache_folder()}: {n_libraries} files, {n_bytes / 1e6:.1f} MB")
    print("anchor: the authors' MATLAB planner, 0.70 s per OCP (1.54 s for its first)")
    if args.json:
        keys = ("step_p50_s", "step_p95_s", "step_max_s", "ocp_p50_s", "converged_share")
        extra = {"warm_up_s": warm_up_s, "cache_files": n_libraries, "cache_bytes": n_bytes}
        out = {k: summary[k] for k in keys} | extra | {"detail": summary}
        args.json.write_text(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
