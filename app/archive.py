"""Download run: the current run's files as ``agv simulate`` writes them, in one zip archive.

``<mode>/trace.csv``, ``<mode>/summary.json`` and ``figures.png``, from a copy of the run's trace
taken between two cycles (the runner thread's), so a download never reads a trace that is
being written.
"""

from __future__ import annotations

import io
import json
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

from agv_core.sim.figures import write_figures
from agv_core.sim.scenario import Scenario
from agv_core.sim.trace import Trace, summary
from agv_core.vehicle.params import VehicleParams


@dataclass(frozen=True)
class RunCopy:
    """What the archive is made of: the run as it was between two cycles."""

    scenario: Scenario
    mode: str
    outcome: str
    time_to_goal: float | None
    budget: str
    wall_time: float
    rows: tuple[tuple[float, ...], ...]
    replans: tuple

    def trace(self) -> Trace:
        return Trace(rows=list(self.rows), replans=list(self.replans))


def run_archive(run: RunCopy) -> bytes:
    """The zip archive of the run's trace.csv, summary.json and figures.png."""
    trace = run.trace()
    result = summary(
        trace,
        run.scenario.name,
        run.mode,
        run.outcome,
        run.time_to_goal,
        run.wall_time,
        run.budget,
    )
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder)
        (out / run.mode).mkdir()
        trace.write_csv(out / run.mode / "trace.csv")
        (out / run.mode / "summary.json").write_text(json.dumps(result, indent=2) + "\n")
        figures = out / "figures.png"
        write_figures(run.scenario, {run.mode: trace}, figures, VehicleParams().F_z_threshold)
        buffer = io.BytesIO()
        with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
            for name in (f"{run.mode}/trace.csv", f"{run.mode}/summary.json", "figures.png"):
                archive.write(out / name, name)
    return buffer.getvalue()
