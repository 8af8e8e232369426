"""OCPs at walking speed with the paper's planning model and with the kinematic blend.

Two single OCPs posed as the planner poses them (``Planner.plan``, cold, the default work
budget): a right turn of about 9 m radius into a pocket closed 8 m east of the start lane (two
phases) and a 6 m lane closed 6 m ahead (one phase), each from 0.5, 1 and 2 m/s, with
``low_speed_model`` "none" (the paper's Eq. 14; plans keep 1 m/s) and "kinematic" (plans keep
``U_floor`` = 0.1 m/s). Prints the Markdown table of docs/planner.md, "Walking speed":

    .venv/bin/python bench/low_speed.py
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from agv_core.planning import ConvexRegion, Goal, Planner, PlannerSettings, PlanningState
from agv_core.vehicle.planning_model import LOW_SPEED_MODELS

NORTH = 0.5 * np.pi


def cases() -> dict[str, tuple[list[ConvexRegion], Goal]]:
    """The sequences (sub-regions in the planner's frame) and goals of the two OCPs."""
    north = ConvexRegion.from_rows([(1, 0, 3), (-1, 0, 3), (0, -1, 5), (0, 1, 12)])
    east = ConvexRegion.from_rows([(0, -1, -6), (0, 1, 12), (-1, 0, 3), (1, 0, 8)])
    dead_end = ConvexRegion.from_rows([(1, 0, 3), (-1, 0, 3), (0, -1, 5), (0, 1, 6)])
    return {
        "turn into a pocket": ([north, east], Goal(80.0, 9.0, approach_deg=0.0)),
        "dead end 6 m ahead": ([dead_end], Goal(0.0, 80.0, approach_deg=90.0)),
    }


def row(case: str, model: str, U0: float) -> str:
    sequence, goal = cases()[case]
    settings = replace(PlannerSettings(), low_speed_model=model)
    plan = Planner(settings).plan(
        PlanningState.first(0.0, 0.0, NORTH, U0), [sequence], goal, closed=[True]
    )
    c = plan.candidates[0]
    U = c.solution.nodes.X[3]
    return (
        f"| {case} | {model} | {U0:g} | {c.status} | {c.iterations} | "
        f"{'yes' if c.success else 'no'} | {c.max_violation:.2f} | {U[0]:.2f} | {U.min():.2f} |"
    )


def main() -> None:
    print("| OCP | low_speed_model | U0 [m/s] | IPOPT status | iterations | success "
          "| largest slack [m] | planned U(0) | lowest planned U |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for case in cases():
        for model in reversed(LOW_SPEED_MODELS):
            for U0 in (0.5, 1.0, 2.0):
                print(row(case, model, U0), flush=True)


if __name__ == "__main__":
    main()
