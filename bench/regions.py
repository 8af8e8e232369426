"""Benchmark: LIDAR scan and LIDAR data processing (paper section 2) on random fields.

Each field has 10-20 obstacles (boxes, circles, regular polygons, L and U shapes) within 110 m of
a random pose; the scan has 361 rays (0.5 deg over 180 deg, range 100 m). Prints median, p95 and
max per step; ``--json PATH`` writes them (``scan_ms_median`` and ``process_ms_median`` included).

Usage: python bench/regions.py [--fields 50] [--repeats 5] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from agv_core.regions import process
from agv_core.sensing import LidarParams, ObstacleSet, scan
from agv_core.sim.clutter import random_field
from agv_core.sim.truck import vehicle_region_settings
from agv_core.vehicle.params import VehicleParams


def _fields(n: int, seed: int) -> list[tuple[tuple[float, float, float], ObstacleSet]]:
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        pose = (rng.uniform(-1e4, 1e4), rng.uniform(-1e4, 1e4), rng.uniform(-np.pi, np.pi))
        polys = random_field(seed * 1000 + k, int(rng.integers(10, 21)), pose)
        out.append((pose, ObstacleSet.from_polygons(polys)))
    return out


def _stats(samples: list[float]) -> dict[str, float]:
    a = np.asarray(samples) * 1e3
    return {
        "median": float(np.median(a)),
        "p95": float(np.percentile(a, 95)),
        "max": float(a.max()),
    }


def main(argv: list[str] | None = None) -> dict[str, float]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fields", type=int, default=50)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    params, settings = LidarParams(), vehicle_region_settings(VehicleParams())
    fields = _fields(args.fields, args.seed)
    scan_t: list[float] = []
    proc_t: list[float] = []
    sizes = []
    for pose, obstacles in fields:
        s = scan(pose, obstacles, params)
        process(s, settings)  # warm-up
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            s = scan(pose, obstacles, params)
            t1 = time.perf_counter()
            region = process(s, settings, speed=20.0)
            t2 = time.perf_counter()
            scan_t.append(t1 - t0)
            proc_t.append(t2 - t1)
        sizes.append(len(region.sub_regions))
    scan_s, proc_s = _stats(scan_t), _stats(proc_t)
    print(
        f"{len(fields)} fields x {args.repeats} repeats, {params.n_rays} rays, "
        f"{np.mean(sizes):.1f} sub-regions on average"
    )
    print(f"{'step':<12}{'median ms':>12}{'p95 ms':>10}{'max ms':>10}{'target ms':>12}")
    for name, st, target in (("scan", scan_s, 2.0), ("process", proc_s, 5.0)):
        print(f"{name:<12}{st['median']:>12.3f}{st['p95']:>10.3f}{st['max']:>10.3f}{target:>12.1f}")
    result = {
        "scan_ms_median": scan_s["median"],
        "scan_ms_p95": scan_s["p95"],
        "scan_ms_max": scan_s["max"],
        "process_ms_median": proc_s["median"],
        "process_ms_p95": proc_s["p95"],
        "process_ms_max": proc_s["max"],
        "n_rays": params.n_rays,
        "fields": len(fields),
        "repeats": args.repeats,
    }
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return result


if __name__ == "__main__":
    main()
