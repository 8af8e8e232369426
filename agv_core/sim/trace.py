"""What a run leaves behind: one row per plant step, one record per replan, and a summary."""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

STEP_COLUMNS = (
    "t",
    "x",
    "y",
    "psi",
    "U",
    "V",
    "r",
    "delta_f",
    "throttle",
    "brake",
    "F_z_fl",
    "F_z_fr",
    "F_z_rl",
    "F_z_rr",
    "a_x",
    "a_y",
    "clearance",
    "gear",
    "replan",
)


@dataclass(frozen=True)
class ReplanRecord:
    """One replanning step: when, how long it took (wall and work seconds), what was chosen."""

    t: float
    step_time_s: float
    step_work_s: float
    candidates: int
    succeeded: int
    chosen: tuple[int, ...] | None
    is_fallback: bool
    reason: str
    cost: float
    iterations: int
    T_p: float
    U_end: float


@dataclass
class Trace:
    """Rows of ``STEP_COLUMNS`` (one per plant step) and the replan records."""

    rows: list[tuple[float, ...]] = field(default_factory=list)
    replans: list[ReplanRecord] = field(default_factory=list)

    def column(self, name: str) -> np.ndarray:
        i = STEP_COLUMNS.index(name)
        return np.array([row[i] for row in self.rows])

    def write_csv(self, path: Path) -> None:
        with path.open("w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(STEP_COLUMNS)
            writer.writerows(self.rows)

    def solve_times(self) -> np.ndarray:
        return np.array([r.step_time_s for r in self.replans])

    def solve_work(self) -> np.ndarray:
        return np.array([r.step_work_s for r in self.replans])


def _stat(values: np.ndarray, fn, empty: float | None = None) -> float | None:
    return empty if len(values) == 0 else float(fn(values))


def summary(
    trace: Trace,
    scenario: str,
    mode: str,
    outcome: str,
    time_to_goal: float | None,
    wall_time: float,
    budget: str,
) -> dict[str, object]:
    """The summary.json of ``agv simulate``: only ``wall_time_s`` and ``solve_time_*`` depend
    on the machine (with the work budget)."""
    solve = trace.solve_times()
    work = trace.solve_work()
    speed = trace.column("U")
    fz = (
        np.array(
            [
                [row[STEP_COLUMNS.index(f"F_z_{w}")] for w in ("fl", "fr", "rl", "rr")]
                for row in trace.rows
            ]
        )
        if trace.rows
        else np.zeros((0, 4))
    )
    clearance = trace.column("clearance")
    finite_clearance = clearance[np.isfinite(clearance)]
    return {
        "scenario": scenario,
        "mode": mode,
        "budget": budget,
        "outcome": outcome,
        "time_to_goal_s": time_to_goal,
        "sim_time_s": trace.rows[-1][0] if trace.rows else 0.0,
        "wall_time_s": wall_time,
        "min_clearance_m": _stat(finite_clearance, np.min),
        "min_rear_fz_n": _stat(fz[:, 2:].ravel(), np.min),
        "min_fz_n": _stat(fz.ravel(), np.min),
        "min_speed_mps": _stat(speed, np.min),
        "max_speed_mps": _stat(speed, np.max),
        "replans": len(trace.replans),
        "fallbacks": sum(r.is_fallback for r in trace.replans),
        "solve_time_p50_s": _stat(solve, np.median),
        "solve_time_p95_s": _stat(solve, lambda s: np.percentile(s, 95)),
        "solve_time_max_s": _stat(solve, np.max),
        "solve_work_p50_s": _stat(work, np.median),
        "solve_work_p95_s": _stat(work, lambda s: np.percentile(s, 95)),
        "solve_work_max_s": _stat(work, np.max),
    }


def finite_or_none(value: float) -> float | None:
    return value if math.isfinite(value) else None
