"""Success rates with Wilson score intervals, and per (mode, speed) statistics of a sweep."""

from __future__ import annotations

import statistics
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from scipy.stats import binomtest

OUTCOMES = ("reached", "collision", "lift_off", "stuck", "timeout")


def wilson(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (SciPy's ``binomtest``); for n = 0
    the interval is [0, 1]."""
    if n < 0 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n, got {successes} of {n}")
    if n == 0:
        return 0.0, 1.0
    interval = binomtest(successes, n).proportion_ci(confidence, method="wilson")
    return float(interval.low), float(interval.high)


def _values(rows: Iterable[Mapping[str, Any]], column: str) -> list[float]:
    return [row[column] for row in rows if row[column] is not None]


def _median(values: Sequence[float]) -> float | None:
    return statistics.median(values) if values else None


@dataclass(frozen=True)
class GroupStats:
    """The runs of one mode at one start speed.

    ``solve_p50`` is the median of the runs' median step times, ``solve_p95`` the median of
    their 95th percentiles, ``solve_max`` the longest step of any run. ``min_clearance`` is the
    smallest over all runs (0 for a collision).
    """

    mode: str
    speed: float
    runs: int
    outcomes: tuple[tuple[str, int], ...]
    median_time_ratio: float | None
    fallbacks: int
    min_clearance: float | None
    lift_offs: int
    solve_p50: float | None
    solve_p95: float | None
    solve_max: float | None

    @property
    def reached(self) -> int:
        return dict(self.outcomes).get("reached", 0)

    @property
    def rate(self) -> float:
        return self.reached / self.runs if self.runs else 0.0

    @property
    def interval(self) -> tuple[float, float]:
        return wilson(self.reached, self.runs)

    def count(self, outcome: str) -> int:
        return dict(self.outcomes).get(outcome, 0)


def group_stats(mode: str, speed: float, rows: Sequence[Mapping[str, Any]]) -> GroupStats:
    counts = {o: 0 for o in OUTCOMES}
    for row in rows:
        counts[row["outcome"]] = counts.get(row["outcome"], 0) + 1
    reached = [row for row in rows if row["outcome"] == "reached"]
    clearances = _values(rows, "min_clearance_m")
    maxima = _values(rows, "solve_time_max_s")
    return GroupStats(
        mode=mode,
        speed=speed,
        runs=len(rows),
        outcomes=tuple(counts.items()),
        median_time_ratio=_median(_values(reached, "time_ratio")),
        fallbacks=sum(row["fallbacks"] for row in rows),
        min_clearance=min(clearances) if clearances else None,
        lift_offs=sum(bool(row["lift_off"]) for row in rows),
        solve_p50=_median(_values(rows, "solve_time_p50_s")),
        solve_p95=_median(_values(rows, "solve_time_p95_s")),
        solve_max=max(maxima) if maxima else None,
    )


def by_group(
    rows: Iterable[Mapping[str, Any]], modes: Sequence[str], speeds: Sequence[float]
) -> list[GroupStats]:
    """Statistics per mode (in the given order) and start speed (ascending)."""
    rows = list(rows)
    return [
        group_stats(mode, speed, [r for r in rows if r["mode"] == mode and r["speed"] == speed])
        for mode in modes
        for speed in sorted(speeds)
    ]


def parting_speed(groups: Sequence[GroupStats]) -> float | None:
    """The lowest start speed where the variable-speed rate exceeds the constant-speed one."""
    rates = {(g.mode, g.speed): g.rate for g in groups if g.runs}
    for speed in sorted({g.speed for g in groups}):
        variable, constant = rates.get(("variable", speed)), rates.get(("constant", speed))
        if variable is not None and constant is not None and variable > constant:
            return speed
    return None
