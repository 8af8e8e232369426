"""``agv simulate``: run a scenario headless in one or both modes, write results and figures.

The output folder is checked before anything runs. Each mode's results are written to a hidden
temporary folder beside their place and renamed into ``OUT/<mode>/`` when complete, so an
interrupted run leaves no half-written folder, and the results of an earlier run in ``OUT``
are removed first, so the folder never mixes two runs.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

from agv_core.sim.closed_loop import Frame, Simulation
from agv_core.sim.figures import write_figures
from agv_core.sim.scenario import Scenario
from agv_core.vehicle.params import VehicleParams

MODE_FILES = frozenset({"summary.json", "trace.csv"})
FIGURES = "figures.png"
MODES = ("variable", "constant")


class OutputError(OSError):
    """An output folder that cannot take the results; the message names it."""


def check_out(out: Path) -> None:
    """Raise OutputError unless ``out`` is (or can be made) a writable folder whose earlier
    contents of ours can be replaced: checked before a run, so it fails in a second, not after
    the simulation."""
    if out.exists() and not out.is_dir():
        raise OutputError(f"{out} exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        Path(tempfile.mkdtemp(prefix=".agv-probe-", dir=out)).rmdir()
    except OSError as exc:
        raise OutputError(f"cannot write in {out}: {exc.strerror or exc}") from None
    for mode in MODES:
        folder = out / mode
        if folder.exists() and not _ours(folder):
            raise OutputError(
                f"{folder} holds files other than agv simulate's "
                f"({', '.join(sorted(MODE_FILES))}); not replacing it"
            )
    if (out / FIGURES).is_dir():
        raise OutputError(f"{out / FIGURES} is a folder; not replacing it")


def _ours(folder: Path) -> bool:
    return folder.is_dir() and all(p.name in MODE_FILES and p.is_file() for p in folder.iterdir())


def clear_earlier(out: Path) -> None:
    """Remove an earlier run's results from ``out`` (only the names this command writes)."""
    for mode in MODES:
        if (out / mode).is_dir():
            shutil.rmtree(out / mode)
    (out / FIGURES).unlink(missing_ok=True)


def progress_bar(mode: str, max_time: float) -> tuple[Callable[[Frame], None], Callable[[], None]]:
    """A tqdm bar over simulated time on stderr, and the function that closes it."""
    from tqdm import tqdm

    bar = tqdm(total=round(max_time, 1), desc=mode, unit="s sim", leave=False, file=sys.stderr)

    def show(frame: Frame) -> None:
        plan = frame.plan
        bar.set_postfix_str(
            f"U={frame.state.u:5.2f} m/s solve {plan.step_time_s * 1e3:4.0f} ms"
            + (" fallback" if plan.is_fallback else ""),
            refresh=False,
        )
        bar.update(round(frame.t, 1) - bar.n)

    return show, bar.close


def _write_mode(sim: Simulation, summary: dict, out: Path, mode: str) -> None:
    partial = Path(tempfile.mkdtemp(prefix=f".{mode}-partial-", dir=out))
    try:
        (partial / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        sim.trace.write_csv(partial / "trace.csv")
        partial.chmod(0o755)
        partial.rename(out / mode)
    finally:
        shutil.rmtree(partial, ignore_errors=True)


def _write_figures(scenario: Scenario, traces: dict, out: Path) -> None:
    handle, name = tempfile.mkstemp(prefix=".figures-partial-", suffix=".png", dir=out)
    os.close(handle)
    try:
        write_figures(scenario, traces, Path(name), VehicleParams().F_z_threshold)
        os.replace(name, out / FIGURES)
    finally:
        Path(name).unlink(missing_ok=True)


def simulate(
    scenario: Scenario, modes: list[str], out: Path, *, bar: bool = False, report: bool = True
) -> dict[str, dict]:
    """Run every mode, write ``out/<mode>/summary.json``, ``trace.csv`` and ``out/figures.png``.

    ``bar``: a progress bar on stderr while a mode runs; ``report``: one line on stderr when a
    mode ends.
    """
    created = not out.exists()
    try:
        check_out(out)
        clear_earlier(out)
        return _run_modes(scenario, modes, out, bar=bar, report=report)
    except BaseException:
        if created and out.is_dir() and not any(out.iterdir()):
            out.rmdir()  # stopped before any result: leave no trace of the run
        raise


def _run_modes(
    scenario: Scenario, modes: list[str], out: Path, *, bar: bool, report: bool
) -> dict[str, dict]:
    traces, summaries = {}, {}
    for mode in modes:
        sim = Simulation(scenario, mode)
        show, close = progress_bar(mode, scenario.max_time) if bar else (None, None)
        try:
            summary = sim.run(show)
        finally:
            if close is not None:
                close()
        if report:
            sys.stderr.write(
                f"[{mode}] {summary['outcome']} at t = {summary['sim_time_s']:.1f} s"
                f" ({summary['wall_time_s']:.1f} s wall)\n"
            )
        _write_mode(sim, summary, out, mode)
        traces[mode], summaries[mode] = sim.trace, summary
    _write_figures(scenario, traces, out)
    return summaries
