#!/usr/bin/env bash
# Regenerate docs/benchmark.md's numbers: 100 seeded random fields at start speeds 10, 15, 20
# and 25 m/s in both modes (800 runs; 22 min with 2 workers on a 2-core machine), then
# print OUT/summary.md. Rerun the same command after an interruption: it does the rest only.
# Usage: bash scripts/benchmark_sweep.sh [OUT]   (default OUT: results/sweep; after the README's
# set-up). Plots: OUT/success_rate.png, OUT/time_ratio.png.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-results/sweep}"
.venv/bin/agv bench fields --n 100 --seed 0 --speeds 10,15,20,25 --modes variable,constant \
  --workers 2 --out "$out" >/dev/null
cat "$out/summary.md"
