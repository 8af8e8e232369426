"""Figures of a run like the paper's Figs. 13-14: path, speed, steering and rear tire loads."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from agv_core.sim.scenario import Scenario
from agv_core.sim.trace import Trace

MODE_STYLE = {"constant": ("Constant U", "C0", "--"), "variable": ("Variable U", "C3", "-")}


def draw_field(ax, scenario: Scenario) -> None:
    for poly in scenario.world().obstacles:
        x, y = poly.exterior.xy
        ax.fill(x, y, color="0.35")
    s, g = scenario.start, scenario.goal
    ax.plot(s.x, s.y, "ko")
    ax.annotate("Start", (s.x, s.y), textcoords="offset points", xytext=(6, -4))
    ax.plot(g.x, g.y, "k*", ms=12)
    ax.annotate("Target", (g.x, g.y), textcoords="offset points", xytext=(6, -4))
    ax.set_aspect("equal")
    ax.set(xlabel="x [m]", ylabel="y [m]")


def write_figures(
    scenario: Scenario, traces: Mapping[str, Trace], path: Path, threshold: float
) -> Path:
    """One PNG at ``path`` with four panels; every mode in ``traces`` is overlaid."""
    fig = Figure(figsize=(12, 7))
    grid = fig.add_gridspec(3, 2, width_ratios=(1, 1.6))
    field = fig.add_subplot(grid[:, 0])
    speed, steer, loads = (fig.add_subplot(grid[i, 1]) for i in range(3))
    draw_field(field, scenario)
    for mode, trace in traces.items():
        label, colour, style = MODE_STYLE[mode]
        t = trace.column("t")
        field.plot(trace.column("x"), trace.column("y"), style, c=colour, label=label)
        speed.plot(t, trace.column("U"), style, c=colour, label=label)
        steer.plot(t, np.degrees(trace.column("delta_f")), style, c=colour, label=label)
        loads.plot(t, trace.column("F_z_rl") / 1e3, style, c=colour, label=f"{label}, rear left")
        loads.plot(t, trace.column("F_z_rr") / 1e3, ":", c=colour, label=f"{label}, rear right")
    loads.axhline(threshold / 1e3, c="k", lw=0.8, label=f"{threshold:.0f} N")
    field.legend(loc="lower right", fontsize=8)
    speed.set(ylabel="U [m/s]")
    steer.set(ylabel="delta_f [deg]")
    loads.set(ylabel="rear F_z [kN]", xlabel="t [s]")
    loads.legend(fontsize=7, ncol=2)
    speed.legend(fontsize=8)
    fig.suptitle(scenario.name)
    fig.tight_layout()
    fig.savefig(path, dpi=110, format="png")
    return path
