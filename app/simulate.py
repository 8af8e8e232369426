"""``agv simulate``: run a scenario headless in one or both modes, write results and figures."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from agv_core.sim.closed_loop import Frame, Simulation
from agv_core.sim.figures import write_figures
from agv_core.sim.scenario import Scenario
from agv_core.vehicle.params import VehicleParams


def progress_printer(mode: str, max_time: float):
    def show(frame: Frame) -> None:
        plan = frame.plan
        note = " fallback" if plan.is_fallback else ""
        sys.stderr.write(
            f"\r[{mode}] t = {frame.t:5.1f}/{max_time:.0f} s  U = {frame.state.u:5.2f} m/s  "
            f"solve {plan.step_time_s * 1e3:5.0f} ms{note:9s}"
        )
        sys.stderr.flush()

    return show


def simulate(scenario: Scenario, modes: list[str], out: Path) -> dict[str, dict]:
    """Run every mode, write ``out/<mode>/summary.json``, ``trace.csv`` and ``out/figures.png``."""
    traces, summaries = {}, {}
    for mode in modes:
        sim = Simulation(scenario, mode)
        summary = sim.run(progress_printer(mode, scenario.max_time))
        sys.stderr.write(
            f"\r[{mode}] {summary['outcome']} at t = {summary['sim_time_s']:.1f} s"
            f" ({summary['wall_time_s']:.1f} s wall)" + " " * 30 + "\n"
        )
        folder = out / mode
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        sim.trace.write_csv(folder / "trace.csv")
        traces[mode], summaries[mode] = sim.trace, summary
    write_figures(scenario, traces, out, VehicleParams().F_z_threshold)
    return summaries
