"""``summary.md``: the per (mode, speed) table and where the two modes part."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from app.sweep.stats import GroupStats, parting_speed

HEADER = (
    "| mode | speed (m/s) | runs | reached | success rate | 95 % Wilson | median time ratio "
    "| collision | lift-off | stuck | timeout | fallbacks | min clearance (m) "
    "| solve p50 / p95 / max (ms) |"
)


@dataclass(frozen=True)
class RunInfo:
    """How the sweep was run, for the summary's heading."""

    fields: int
    seed: int
    generator: str  # the generator's settings, one line
    invocations: tuple[dict[str, Any], ...]  # sweep.json's record, the last one is this one
    mean_run_wall_s: float | None  # the runs' mean closed-loop wall time (all rows)

    def run_time(self) -> str:
        """Where and how long the sweep ran, summed over its recorded invocations."""
        last = self.invocations[-1]
        total = sum(i["elapsed_s"] for i in self.invocations)
        ran = sum(i["ran"] for i in self.invocations)
        many = len(self.invocations)
        mean = "-" if self.mean_run_wall_s is None else f"{self.mean_run_wall_s:.1f} s"
        return (
            f"Ran {ran} runs in {total / 60:.1f} min of wall time over {many} recorded "
            f"invocation{'s' if many > 1 else ''} (sweep.json; killed ones are not recorded); "
            f"the last on {last['machine']} with {last['pool']}. Mean closed-loop wall time "
            f"per run: {mean}."
        )


def _num(value: float | None, fmt: str) -> str:
    return "-" if value is None else format(value, fmt)


def _ms(value: float | None) -> str:
    return "-" if value is None else f"{value * 1e3:.0f}"


def table_row(g: GroupStats) -> str:
    low, high = g.interval
    cells = [
        g.mode,
        f"{g.speed:g}",
        str(g.runs),
        str(g.reached),
        f"{g.rate:.2f}",
        f"[{low:.3f}, {high:.3f}]",
        _num(g.median_time_ratio, ".3f"),
        str(g.count("collision")),
        str(g.lift_offs),
        str(g.count("stuck")),
        str(g.count("timeout")),
        str(g.fallbacks),
        _num(g.min_clearance, ".2f"),
        f"{_ms(g.solve_p50)} / {_ms(g.solve_p95)} / {_ms(g.solve_max)}",
    ]
    return "| " + " | ".join(cells) + " |"


def table(groups: Sequence[GroupStats]) -> str:
    separator = "|" + "|".join("---" for _ in range(HEADER.count("|") - 1)) + "|"
    return "\n".join([HEADER, separator, *(table_row(g) for g in groups)])


def _rate(g: GroupStats) -> str:
    low, high = g.interval
    return f"{g.rate:.2f} [{low:.2f}, {high:.2f}]"


def parting_line(groups: Sequence[GroupStats]) -> str:
    """Where the variable-speed rate first exceeds the constant-speed one (or that it does not)."""
    modes = {g.mode for g in groups if g.runs}
    if not {"variable", "constant"} <= modes:
        return "Variable and constant speed were not both run: there is nothing to compare."
    at = {(g.mode, g.speed): g for g in groups if g.runs}
    speed = parting_speed(groups)
    if speed is None:
        line = "The modes do not part: the variable-speed rate exceeds the constant-speed rate "
        line += "at no start speed."
    else:
        v, c = at[("variable", speed)], at[("constant", speed)]
        overlap = v.interval[0] <= c.interval[1]
        line = (
            f"The modes part at {speed:g} m/s: variable {_rate(v)} against constant {_rate(c)} "
            f"(the 95 % intervals {'overlap' if overlap else 'do not overlap'})."
        )
    speeds = sorted({g.speed for g in groups})
    below = [
        s
        for s in speeds
        if ("variable", s) in at
        and ("constant", s) in at
        and at[("constant", s)].rate > at[("variable", s)].rate
    ]
    if below:
        line += " The constant-speed rate is higher at " + ", ".join(f"{s:g}" for s in below)
        line += " m/s."
    else:
        line += " The variable-speed rate is at least the constant-speed rate at every speed."
    return line


def summary_text(groups: Sequence[GroupStats], info: RunInfo) -> str:
    return "\n".join(
        [
            "# Sweep over random obstacle fields",
            "",
            f"{info.fields} fields, seed {info.seed}; generator: {info.generator}.",
            info.run_time(),
            "",
            table(groups),
            "",
            parting_line(groups),
            "",
            "Success: outcome `reached`. Time ratio: time to goal over the straight-line time at "
            "the start speed (reached runs only). Solve times: median of the runs' p50 and p95, "
            "and the longest step of any run. See docs/benchmark.md.",
            "",
        ]
    )


def write_summary(path: Path, groups: Sequence[GroupStats], info: RunInfo) -> None:
    path.write_text(summary_text(groups, info), encoding="utf-8")
