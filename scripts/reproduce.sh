#!/usr/bin/env bash
# Regenerate docs/reproduction.md's results: both paper scenarios in both modes.
# Usage: bash scripts/reproduce.sh   (after the README's set-up; writes out/ and docs/img/)
set -euo pipefail
cd "$(dirname "$0")/.."
for s in paper_s1 paper_s2; do
  .venv/bin/agv simulate "assets/scenarios/$s.toml" --mode both --out "out/$s"
  cp "out/$s/figures.png" "docs/img/reproduction_$s.png"
done
.venv/bin/python - <<'PY'
import json
for s in ("paper_s1", "paper_s2"):
    for mode in ("variable", "constant"):
        d = json.load(open(f"out/{s}/{mode}/summary.json"))
        goal = d["time_to_goal_s"]
        print(f"{s:9s} {mode:9s} {d['outcome']:9s} t_goal={goal if goal is None else round(goal, 2)} "
              f"t_end={d['sim_time_s']:.2f} U=[{d['min_speed_mps']:.2f}, {d['max_speed_mps']:.2f}] "
              f"min_rear_Fz={d['min_rear_fz_n']:.0f} clearance={d['min_clearance_m']:.2f} "
              f"wall={d['wall_time_s']:.1f} fallbacks={d['fallbacks']}/{d['replans']} "
              f"solve p50/p95/max={d['solve_time_p50_s']:.3f}/{d['solve_time_p95_s']:.3f}/{d['solve_time_max_s']:.3f} "
              f"work p50/p95/max={d['solve_work_p50_s']:.3f}/{d['solve_work_p95_s']:.3f}/{d['solve_work_max_s']:.3f}")
PY
