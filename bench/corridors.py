"""Success rates on corridor fields: straight, S-bend and 90 deg corner, per free width, mode,
planner footprint and planning model at walking speed.

Every run is a closed-loop ``Simulation`` of one ``agv_core.sim.corridors`` field under the
default work budget (so the same arguments give the same table on any machine). The variants of
one kind and width differ in the start: speed (``--speeds``) and distance of the planning point
from the right-hand wall (``--gaps``; 1.75 m is the processor's erosion distance). Success is
``reached``; the interval is the 95 % Wilson score interval (``app.sweep.stats.wilson``).

    .venv/bin/python bench/corridors.py [--kinds straight s_bend corner] [--widths 4.5 5.5 7 9]
        [--speeds 6 10] [--gaps 1.75 2.5] [--modes variable constant]
        [--footprints point body] [--radius 30] [--low-speed-models kinematic none]
        [--workers 1] [--json out.json]

prints one JSON line per run and the Markdown table of docs/benchmark.md, "Corridors".
"""

from __future__ import annotations

import argparse
import itertools
import os
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

from pool import run_cases

from agv_core.planning.footprint import FOOTPRINTS
from agv_core.planning.settings import PlannerSettings
from agv_core.sim.closed_loop import Simulation
from agv_core.sim.corridors import KINDS, CorridorSpec, make_corridor
from agv_core.vehicle.planning_model import LOW_SPEED_MODELS
from app.sweep.stats import wilson


def run(
    kind: str,
    width: float,
    speed: float,
    gap: float,
    mode: str,
    footprint: str = "point",
    radius: float = CorridorSpec.radius,
    low_speed: str = "kinematic",
) -> dict[str, object]:
    """One closed-loop run; its outcome and a few numbers of its summary."""
    spec = CorridorSpec(
        kind=kind,
        free_width=width,
        start_speed=speed,
        start_gap=gap,
        footprint=footprint,
        radius=radius,
    )
    settings = PlannerSettings(low_speed_model=low_speed)
    sim = Simulation(make_corridor(spec), mode, planner_settings=settings)
    s = sim.run()
    keys = (
        "outcome",
        "fallbacks",
        "min_clearance_m",
        "min_speed_mps",
        "time_to_goal_s",
        "solve_time_p50_s",
        "solve_time_p95_s",
    )
    return {"kind": kind, "width": width, "speed": speed, "gap": gap, "mode": mode,
            "footprint": footprint, "radius": radius, "low_speed": low_speed,
            **{k: s.get(k) for k in keys}}  # fmt: skip


def table(rows: list[dict[str, object]]) -> str:
    """Markdown table: per kind, width, mode, footprint and (with more than one) low-speed
    model, reached / runs, rate and its interval."""
    groups: dict[tuple[str, float, str, str, str], list[dict[str, object]]] = {}
    for r in rows:
        key = (r["kind"], r["width"], r["mode"], r.get("footprint", "point"),
               r.get("low_speed", "kinematic"))  # fmt: skip
        groups.setdefault(key, []).append(r)
    models = len({key[4] for key in groups}) > 1
    head = "| corridor | free width [m] | mode | footprint |" + (" low speed |" if models else "")
    head += " reached / runs | rate | 95 % Wilson | others |"
    lines = [head, "|---" * (8 + models) + "|"]
    for (kind, width, mode, foot, model), runs in sorted(
        groups.items(), key=lambda kv: (KINDS.index(kv[0][0]), *kv[0][1:])
    ):
        n, k = len(runs), sum(r["outcome"] == "reached" for r in runs)
        lo, hi = wilson(k, n)
        other = sorted({str(r["outcome"]) for r in runs} - {"reached"})
        lines.append(
            f"| {kind} | {width:g} | {mode} | {foot} |"
            + (f" {model} |" if models else "")
            + f" {k} / {n} | {k / n:.2f} | {lo:.2f}-{hi:.2f} | {', '.join(other) or '-'} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kinds", nargs="+", default=list(KINDS), choices=KINDS)
    parser.add_argument("--widths", nargs="+", type=float, default=[4.5, 5.5, 7.0, 9.0])
    parser.add_argument("--speeds", nargs="+", type=float, default=[6.0, 10.0])
    parser.add_argument("--gaps", nargs="+", type=float, default=[1.75, 2.5])
    parser.add_argument("--modes", nargs="+", default=["variable", "constant"])
    parser.add_argument("--footprints", nargs="+", default=["point"], choices=FOOTPRINTS)
    parser.add_argument("--radius", type=float, default=CorridorSpec.radius)
    parser.add_argument(
        "--low-speed-models", nargs="+", default=["kinematic"], choices=LOW_SPEED_MODELS
    )
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    # the footprints of one start run side by side, so a partial run compares them
    cases = [
        (kind, width, speed, gap, mode, foot, args.radius, model)
        for speed, gap, kind, width, mode, foot, model in itertools.product(
            args.speeds, args.gaps, args.kinds, args.widths, args.modes, args.footprints,
            args.low_speed_models,
        )
    ]  # fmt: skip
    run_cases(run, cases, args.workers, table, args.json)


if __name__ == "__main__":
    main()
