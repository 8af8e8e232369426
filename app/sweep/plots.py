"""The sweep's figures: success rate against start speed, and the time-ratio distributions."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from app.sweep.stats import GroupStats

COLOURS = {"variable": "tab:blue", "constant": "tab:orange", "static": "tab:green"}


def plot_success_rate(groups: Sequence[GroupStats], path: Path) -> None:
    """Success rate per mode against start speed, with 95 % Wilson intervals as error bars."""
    fig = Figure(figsize=(6.4, 4.2))
    ax = fig.subplots()
    for mode in dict.fromkeys(g.mode for g in groups):
        mine = [g for g in groups if g.mode == mode and g.runs]
        if not mine:
            continue
        speeds = [g.speed for g in mine]
        rates = [g.rate for g in mine]
        low = [max(g.rate - g.interval[0], 0.0) for g in mine]
        high = [max(g.interval[1] - g.rate, 0.0) for g in mine]
        ax.errorbar(
            speeds, rates, yerr=[low, high], marker="o", capsize=4, label=mode,
            color=COLOURS.get(mode),
        )  # fmt: skip
    ax.set_xlabel("start speed (m/s)")
    ax.set_ylabel("success rate (reached)")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(title="mode")
    ax.set_title("Success rate with 95 % Wilson intervals")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def plot_time_ratio(
    rows: Sequence[Mapping[str, Any]], modes: Sequence[str], speeds: Sequence[float], path: Path
) -> None:
    """Box plots of time to goal over straight-line time, per start speed and mode."""
    fig = Figure(figsize=(6.4, 4.2))
    ax = fig.subplots()
    speeds = sorted(speeds)
    width = 0.8 / max(len(modes), 1)
    for k, mode in enumerate(modes):
        data, positions = [], []
        for i, speed in enumerate(speeds):
            ratios = [
                r["time_ratio"]
                for r in rows
                if r["mode"] == mode and r["speed"] == speed and r["time_ratio"] is not None
            ]
            if ratios:
                data.append(ratios)
                positions.append(i + (k - (len(modes) - 1) / 2) * width)
        if data:
            box = ax.boxplot(data, positions=positions, widths=0.9 * width, patch_artist=True)
            for patch in box["boxes"]:
                patch.set_facecolor(COLOURS.get(mode, "tab:grey"))
                patch.set_alpha(0.6)
            ax.plot([], [], "s", color=COLOURS.get(mode, "tab:grey"), alpha=0.6, label=mode)
    ax.set_xticks(range(len(speeds)), [f"{s:g}" for s in speeds])
    ax.set_xlabel("start speed (m/s)")
    ax.set_ylabel("time to goal / straight-line time")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(title="mode")
    ax.set_title("Time-to-goal ratio of the runs that reached the goal")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
