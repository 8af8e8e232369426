"""Does the reach test remove only sequences the planner cannot follow?

Drives the LIDAR fields of ``bench/solve_time.py`` (scripted, as there), and at every step
partitions the scan twice: with the reach test (``regions.feasibility``) and with the
turning-circle test alone. Every sequence of the second that ends in an opening the reach test
rules out is solved on its own, cold, with a 5 s cap instead of 0.2 s. A sequence the OCP then
solves (sub-region slack within ``max_region_violation``) would be a wrong removal.

    .venv/bin/python bench/reach_check.py [--seeds 1 2 3] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np
from solve_time import FIELDS, REGIONS, VEHICLE, drive

from agv_core.planning import Planner, PlannerSettings, PlanningState, union_test
from agv_core.regions import process


def check(seeds: list[int]) -> dict[str, dict[str, float]]:
    planner = Planner(PlannerSettings(), VEHICLE)
    planner.warm_up()
    long = Planner(PlannerSettings(solve_time_cap=5.0, step_time_cap=30.0), VEHICLE)
    circles, reach = replace(REGIONS, reach_test=False), REGIONS
    out = {}
    for name in ("paper_s1", "gates"):
        field = FIELDS[name]()
        goal = (field.goal.x, field.goal.y)
        row = {"states": 0, "sequences": 0, "removed": 0, "solvable": 0, "removed_slack_m": []}
        states: list[PlanningState] = []
        for seed in seeds:
            drive(planner, field, 120, seed, lambda st, _plan, keep=states: keep.append(st))
        for s in states:
            sensed = field.scan_at(s)
            kw = {"goal": goal, "speed": max(s.U, 0.0), "accel": s.a_x_carry}
            loose, tight = process(sensed, circles, **kw), process(sensed, reach, **kw)
            ruled_out = {q.index for q in tight.sub_regions if not q.feasible}
            row["states"] += 1
            row["sequences"] += len(loose.sequences)
            for q in loose.sequences:
                if q.opening not in ruled_out:
                    continue
                sequence = [loose.sub_regions[i] for i in q.indices]
                long.reset()
                c = long.plan(s, [sequence], field.goal, union_test(sequence)).candidates[0]
                row["removed"] += 1
                row["solvable"] += int(c.success)
                row["removed_slack_m"].append(c.max_violation)
        slack = row.pop("removed_slack_m")
        row["slack_min_m"] = float(np.min(slack)) if slack else float("nan")
        row["slack_median_m"] = float(np.median(slack)) if slack else float("nan")
        out[name] = row
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    result = check(args.seeds)
    print(f"{'field':10s}{'states':>8s}{'sequences':>11s}{'removed':>9s}{'solvable':>10s}"
          f"{'slack min / median [m]':>25s}")  # fmt: skip
    for name, r in result.items():
        print(f"{name:10s}{r['states']:8d}{r['sequences']:11d}{r['removed']:9d}{r['solvable']:10d}"
              f"{r['slack_min_m']:12.2f} / {r['slack_median_m']:.2f}")  # fmt: skip
    if args.json:
        args.json.write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
