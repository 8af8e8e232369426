"""Each speed lever of the planner alone and together, measured alternately in one sitting.

Runs ``bench/solve_time.py`` (its default drive) once per configuration and round, the
configurations taking turns so that a change of the machine's load hits all of them alike, and
prints a Markdown table of the medians over the rounds of step p95, step max, converged share and
ms per IPOPT iteration, with ratios to the interpreted serial planner taken within each round
(so that a load that drifts between rounds cancels) and then their median. ``--baseline DIR`` adds a
checkout of another commit (its own ``bench/solve_time.py``, default options). The compiled
libraries must be in the cache already (one ``solve_time.py --codegen on`` run makes them), or
the first "on" run pays for the compile.

    .venv/bin/python bench/levers.py [--rounds 3] [--baseline /path/to/checkout] [--json out.json]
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
REFERENCE = "interpreted, serial"
KEYS = ("step_p95_s", "step_max_s", "converged_share")


def run_once(root: Path, options: list[str]) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "out.json"
        env = os.environ | {"PYTHONPATH": str(root), "OMP_NUM_THREADS": "1"}
        subprocess.run(
            [sys.executable, str(root / "bench" / "solve_time.py"), *options, "--json", str(out)],
            cwd=root, env=env, check=True, capture_output=True,
        )  # fmt: skip
        data = json.loads(out.read_text())
    detail = data.get("detail", {})
    return {k: data[k] for k in KEYS} | {"ms_per_iteration": detail.get("ms_per_iteration")}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--baseline", type=Path, help="checkout of a commit to compare with")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    runs: dict[str, list[tuple[Path, list[str]]]] = {
        name: [(ROOT, options)] for name, options in CONFIGS.items()
    }
    if args.baseline is not None:
        runs = {f"baseline {args.baseline.name}": [(args.baseline.resolve(), [])]} | runs
    results: dict[str, list[dict]] = {name: [] for name in runs}
    for i in range(args.rounds):
        for name, ((root, options),) in runs.items():
            results[name].append(run_once(root, options))
            print(f"round {i + 1}: {name}: {results[name][-1]}", file=sys.stderr)
    table = {
        name: {k: statistics.median(r[k] for r in rs) for k in (*KEYS, "ms_per_iteration")}
        for name, rs in results.items()
    }
    ref = results[REFERENCE]
    for name, rs in results.items():  # ratios within each round, then their median
        for k in ("step_p95_s", "step_max_s", "ms_per_iteration"):
            ratios = [a[k] / b[k] for a, b in zip(ref, rs, strict=True)]
            table[name][f"{k}_ratio"] = statistics.median(ratios)
    print(f"{args.rounds} alternating rounds; values: medians over the rounds; ratios: "
          f"{REFERENCE} / this, within each round, then their median\n")  # fmt: skip
    print("| configuration | step p95 s | step max s | converged | ms/iteration | p95 ratio | "
          "max ratio | ms/iteration ratio |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    for name, row in table.items():
        print(
            f"| {name} | {row['step_p95_s']:.3f} | {row['step_max_s']:.3f} | "
            f"{row['converged_share']:.3f} | {row['ms_per_iteration']:.2f} | "
            f"{row['step_p95_s_ratio']:.2f} | {row['step_max_s_ratio']:.2f} | "
            f"{row['ms_per_iteration_ratio']:.2f} |"
        )
    if args.json:
        args.json.write_text(json.dumps({"medians": table, "runs": results}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
