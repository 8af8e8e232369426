"""Reproduce the paper's plant figures with the 14-DoF plant; print measured against paper.

    python bench/vehicle_validation.py [--json PATH] [--codegen on]

What is measured and how: see ``agv_core/plant/validation.py``. Targets: top speed
28-33 m/s; each K within 20 % of the paper; Fz error <= 0.10; envelope error <= 0.20;
plant_wall_per_sim_s <= 0.02 (``plant_cpu_per_sim_s``: the same run's CPU time, without the
time spent waiting for a core on a loaded machine).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from agv_core.plant.plant import Plant
from agv_core.plant.validation import validate


def main() -> None:
    parser = argparse.ArgumentParser(description="Reproduce the paper's plant figures.")
    parser.add_argument("--json", type=Path, help="write the measured figures to this file")
    parser.add_argument(
        "--codegen",
        choices=("off", "on"),
        default="off",
        help="on: the plant's step function compiled to C (cached, agv_core.codegen)",
    )
    args = parser.parse_args()
    report = validate(Plant(codegen=args.codegen))
    print(report.table())
    if args.json:
        args.json.write_text(json.dumps(report.figures, indent=2) + "\n")


if __name__ == "__main__":
    main()
