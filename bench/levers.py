"""Each speed lever of the planner alone and together, measured alternately in one sitting.

Runs ``bench/solve_time.py`` (its default drive) once per configuration and round, the
configurations taking turns so that a change of the machine's load hits all of them alike, and
prints a Markdown table of the medians over the rounds of step p95, step max, converged share and
ms per IPOPT iteration, with ratios to the interpreted serial planner taken within each round
(so that a load that drifts between rounds cancels) and then their median. ``--baseline DIR`` adds a
checkout of another commit (its own ``bench/solve_time.py``, default options). The compiled
libraries must be in the cache already (one ``solve_time.py --codegen on`` run makes them), or
the first "on" run pays for the compile. ``--solvers`` compares IPOPT and FATROP instead
(``--solver ipopt|fatrop``, interpreted; ``--solvers --codegen on`` compiled, which needs
FATROP's own libraries in the cache).

    .venv/bin/python bench/levers.py [--rounds 3] [--baseline /path/to/checkout] [--json out.json]
    .venv/bin/python bench/levers.py --solvers [--rounds 2] [--codegen off|on] [--field gates]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIGS: dict[str, list[str]] = {
    "interpreted, serial": ["--codegen", "off"],
    "compiled, serial": ["--codegen", "on"],
    "interpreted, 2 workers": ["--codegen", "off", "--workers", "2"],
    "compiled, 2 workers": ["--codegen", "on", "--workers", "2"],
}
KEYS = ("step_p95_s", "step_max_s", "converged_share")
SOLVER_NAMES = {"ipopt": "IPOPT", "fatrop": "FATROP"}


def solver_configs(codegen: str) -> dict[str, list[str]]:
    """IPOPT against FATROP on the same code path; the first is the reference."""
    path = "compiled" if codegen == "on" else "interpreted"
    return {
        f"{SOLVER_NAMES[name]}, {path}": ["--solver", name, "--codegen", codegen]
        for name in SOLVER_NAMES
    }


def run_once(root: Path, options: list[str], timeout_s: float | None = None) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "out.json"
        env = os.environ | {"PYTHONPATH": str(root), "OMP_NUM_THREADS": "1"}
        subprocess.run(
            [sys.executable, str(root / "bench" / "solve_time.py"), *options, "--json", str(out)],
            cwd=root, env=env, check=True, capture_output=True, timeout=timeout_s,
        )  # fmt: skip
        data = json.loads(out.read_text())
    detail = data.get("detail", {})
    extra = {k: detail.get(k) for k in ("ms_per_iteration", "iterations", "usable_share")}
    return {k: data[k] for k in KEYS} | extra


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--baseline", type=Path, help="checkout of a commit to compare with")
    parser.add_argument("--json", type=Path)
    parser.add_argument("--solvers", action="store_true", help="IPOPT against FATROP")
    parser.add_argument("--codegen", choices=("off", "on"), default="off", help="with --solvers")
    parser.add_argument("--field", help="one field of solve_time.py instead of all three")
    parser.add_argument("--timeout", type=float, help="seconds one run may take (then it fails)")
    args = parser.parse_args(argv)
    configs = solver_configs(args.codegen) if args.solvers else CONFIGS
    if args.field:
        configs = {name: [*options, "--field", args.field] for name, options in configs.items()}
    reference = next(iter(configs))
    runs: dict[str, list[tuple[Path, list[str]]]] = {
        name: [(ROOT, options)] for name, options in configs.items()
    }
    if args.baseline is not None:
        runs = {f"baseline {args.baseline.name}": [(args.baseline.resolve(), [])]} | runs
    results: dict[str, list[dict]] = {name: [] for name in runs}
    load_start = os.getloadavg()[0]
    for i in range(args.rounds):
        for name, ((root, options),) in runs.items():
            results[name].append(run_once(root, options, args.timeout))
            print(f"round {i + 1}: {name}: {results[name][-1]}", file=sys.stderr)
    columns = (*KEYS, "ms_per_iteration", "iterations", "usable_share")
    table = {
        name: {k: statistics.median(r[k] for r in rs) for k in columns}
        for name, rs in results.items()
    }
    ref = results[reference]
    for name, rs in results.items():  # ratios within each round, then their median
        for k in ("step_p95_s", "step_max_s", "ms_per_iteration", "iterations"):
            ratios = [a[k] / b[k] for a, b in zip(ref, rs, strict=True)]
            table[name][f"{k}_ratio"] = statistics.median(ratios)
    print(f"{args.rounds} alternating rounds; values: medians over the rounds; ratios: "
          f"{reference} / this, within each round, then their median; load average "
          f"{load_start:.1f} at the start, {os.getloadavg()[0]:.1f} at the end\n")  # fmt: skip
    print(
        "| configuration | step p95 s | step max s | converged | usable | ms/iteration | "
        "iterations | p95 ratio | max ratio | ms/iteration ratio | iterations ratio |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, row in table.items():
        print(
            f"| {name} | {row['step_p95_s']:.3f} | {row['step_max_s']:.3f} | "
            f"{row['converged_share']:.3f} | {row['usable_share']:.3f} | "
            f"{row['ms_per_iteration']:.2f} | {row['iterations']:.0f} | "
            f"{row['step_p95_s_ratio']:.2f} | {row['step_max_s_ratio']:.2f} | "
            f"{row['ms_per_iteration_ratio']:.2f} | {row['iterations_ratio']:.2f} |"
        )
    if args.json:
        args.json.write_text(json.dumps({"medians": table, "runs": results}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
