"""The sweep: write the fields, run every (field, speed, mode) not yet in results.csv, report.

Runs are submitted field by field (every speed and mode of field 0 first), and each finished
run is appended to ``results.csv`` at once, so an interrupted sweep loses only the runs that
were in flight; a rerun with the same arguments does the rest. Once every run is done the file
is rewritten in key order, so a finished sweep's file does not depend on the workers.
``sweep.json`` keeps the generator's settings: a folder is never extended with fields drawn
differently.
"""

from __future__ import annotations

import json
import os
import platform
import socket
import statistics
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from tqdm import tqdm

from agv_core.sim.fields import GENERATOR_VERSION, FieldSpec, field_at_speeds
from agv_core.sim.scenario import dumps
from app.sweep.plots import plot_success_rate, plot_time_ratio
from app.sweep.pools import Pool, open_pool
from app.sweep.report import RunInfo, write_summary
from app.sweep.results import ResultsWriter, read_rows, sort_rows
from app.sweep.rows import Key, key_of
from app.sweep.stats import GroupStats, by_group
from app.sweep.task import run_task

PER_FIELD = ("seed", "index", "start_speed")  # FieldSpec fields the sweep sets itself


class SweepInputError(ValueError):
    """The output folder cannot take this sweep (exit status 2)."""


class SweepRunError(RuntimeError):
    """A run raised instead of returning its row."""


@dataclass(frozen=True)
class SweepConfig:
    """One sweep: ``n`` fields of ``seed`` at every speed in every mode, into ``out``."""

    n: int
    seed: int
    speeds: tuple[float, ...]
    modes: tuple[str, ...]
    out: Path
    workers: int = 2
    scheduler: str | None = None
    base: FieldSpec = field(default_factory=FieldSpec)
    progress: bool = True

    @property
    def results_path(self) -> Path:
        return self.out / "results.csv"


@dataclass(frozen=True)
class PendingRun:
    key: Key
    scenario_toml: str

    @property
    def name(self) -> str:
        k = self.key
        return f"agv-field-{k.seed}-{k.field}-{k.speed:g}-{k.mode}"


@dataclass(frozen=True)
class SweepResult:
    rows: list[dict[str, Any]]
    groups: list[GroupStats]
    ran: int  # runs done by this invocation
    elapsed_s: float  # this invocation's wall time


def generator_settings(base: FieldSpec) -> dict[str, Any]:
    """The generator's settings shared by every field of a sweep (JSON-ready)."""
    settings = {k: v for k, v in asdict(base).items() if k not in PER_FIELD}
    return json.loads(json.dumps({"version": GENERATOR_VERSION, **settings}))


def describe_generator(base: FieldSpec) -> str:
    weights = ":".join(f"{w:g}" for w in base.shape_weights)
    return (
        f"corridor {base.corridor_length:g} x {base.corridor_width:g} m, "
        f"{base.obstacle_count} obstacle(s) ({base.density:g} per 1000 m^2 of the "
        f"{base.zone_length:g} m obstacle zone), sizes {base.size_min:g}-{base.size_max:g} m, "
        f"box:circle:polygon {weights}, start-free {_describe_start_free(base)}, goal-free "
        f"{base.goal_clear:g} m, goal tolerance {base.goal_tolerance:g} m" + _describe_noise(base)
    )


def _describe_start_free(base: FieldSpec) -> str:
    if base.stop_room == 0.0:
        return f"{base.start_clear:g} m"
    return (
        f"{base.start_clear:g} m or the stopping distance from the start speed + "
        f"{base.stop_room:g} m if longer (the corridor growing by as much)"
    )


def _describe_noise(base: FieldSpec) -> str:
    if base.lidar_noise_std == 0.0 and base.lidar_dropout == 0.0:
        return ""
    return (
        f", LIDAR range noise {base.lidar_noise_std:g} m (standard deviation) and dropout "
        f"{base.lidar_dropout:g}"
    )


def check_folder(config: SweepConfig) -> None:
    """Create the folder; refuse one whose fields were drawn with other generator settings."""
    path = config.out / "sweep.json"
    wanted = {"generator": generator_settings(config.base)}
    if path.exists():
        try:
            stored = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise SweepInputError(f"--out: cannot read {path}: {exc}") from None
        if stored.get("generator") != wanted["generator"]:
            theirs = stored.get("generator", {})
            diff = [k for k in wanted["generator"] if theirs.get(k) != wanted["generator"][k]]
            raise SweepInputError(
                f"--out: {config.out} holds a sweep with other generator settings "
                f"({', '.join(diff) or 'unknown'}); use another folder"
            )
        return
    try:
        config.out.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(wanted, indent=2) + "\n", encoding="utf-8")
    except OSError as exc:
        raise SweepInputError(f"--out: cannot write {config.out}: {exc}") from None


def write_fields(config: SweepConfig) -> list[PendingRun]:
    """Write every field at every speed to ``out/fields/`` and list the runs, field by field."""
    folder = config.out / "fields"
    folder.mkdir(parents=True, exist_ok=True)
    speeds = tuple(sorted(config.speeds))
    runs = []
    for index in range(config.n):
        spec = replace(config.base, seed=config.seed, index=index, start_speed=speeds[0])
        for speed, scenario in field_at_speeds(spec, speeds).items():
            text = dumps(scenario)
            (folder / f"{scenario.name}.toml").write_text(text, encoding="utf-8")
            for mode in config.modes:
                runs.append(PendingRun(Key(index, config.seed, speed, mode), text))
    return runs


def _progress(config: SweepConfig, total: int, done: int) -> tqdm:
    return tqdm(
        total=total,
        initial=done,
        unit="run",
        desc="agv bench fields",
        file=sys.stderr,
        disable=not config.progress,
        dynamic_ncols=True,
        mininterval=1.0,
    )


@dataclass
class Tally:
    """Runs finished by this invocation (kept up to date while it runs)."""

    ran: int = 0
    reached: int = 0


def execute(pool: Pool, runs: list[PendingRun], config: SweepConfig, done: int, tally: Tally):
    """Run ``runs`` on ``pool``, appending each row to results.csv as it finishes."""
    futures = {}
    for run in runs:
        k = run.key
        future = pool.submit(
            run.name, run_task, run.scenario_toml, k.mode, k.speed, k.field, k.seed
        )
        futures[future] = run
    with (
        ResultsWriter(config.results_path) as writer,
        _progress(config, done + len(runs), done) as bar,
    ):
        for future in pool.completed(futures):
            run = futures[future]
            try:
                row = future.result()
            except Exception as exc:
                raise SweepRunError(f"{run.name}: {type(exc).__name__}: {exc}") from exc
            writer.append(row)
            tally.ran += 1
            tally.reached += row["outcome"] == "reached"
            bar.set_postfix_str(f"reached {tally.reached}/{tally.ran}", refresh=False)
            bar.update(1)


def machine() -> str:
    """This machine in a few words, for the record of an invocation."""
    return f"{socket.gethostname()}, {os.cpu_count()} CPUs, {platform.platform(terse=True)}"


def record_invocation(config: SweepConfig, entry: dict[str, Any]) -> list[dict[str, Any]]:
    """Append one invocation to sweep.json; returns all recorded invocations."""
    path = config.out / "sweep.json"
    data = json.loads(path.read_text(encoding="utf-8"))
    data.setdefault("invocations", []).append(entry)
    path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    return data["invocations"]


def run_sweep(config: SweepConfig, pool: Pool | None = None) -> SweepResult:
    """Do the runs not yet in results.csv, then write summary.md and the plots.

    Each invocation that ends (also by an error or Ctrl-C, not by SIGKILL) is recorded in
    sweep.json with its run count, wall time, pool and machine.
    """
    started_at = datetime.now(UTC).isoformat(timespec="seconds")
    started = time.perf_counter()
    own_pool = pool is None
    if own_pool:  # connect first: an unreachable scheduler fails before anything is written
        pool = open_pool(config.workers, config.scheduler, config.out / "logs")
    tally, accepted, finished = Tally(), False, False
    try:
        check_folder(config)
        accepted = True
        (config.out / "logs").mkdir(exist_ok=True)
        runs = write_fields(config)
        done = {key_of(row) for row in read_rows(config.results_path)}
        pending = [run for run in runs if run.key not in done]
        execute(pool, pending, config, len(runs) - len(pending), tally)
        sort_rows(config.results_path)
        finished = True
    finally:
        if own_pool:
            pool.close(cancel=not finished)
        if accepted:
            entry = {
                "started": started_at,
                "ran": tally.ran,
                "elapsed_s": round(time.perf_counter() - started, 1),
                "finished": finished,
                "pool": pool.description,
                "machine": machine(),
            }
            invocations = record_invocation(config, entry)
    wanted = {run.key for run in runs}
    rows = [row for row in read_rows(config.results_path) if key_of(row) in wanted]
    groups = report(config, rows, invocations)
    return SweepResult(rows, groups, tally.ran, entry["elapsed_s"])


def report(
    config: SweepConfig, rows: list[dict[str, Any]], invocations: list[dict[str, Any]]
) -> list[GroupStats]:
    """Write summary.md, success_rate.png and time_ratio.png; returns the table's groups."""
    groups = by_group(rows, config.modes, config.speeds)
    walls = [row["wall_time_s"] for row in rows]
    info = RunInfo(
        fields=config.n,
        seed=config.seed,
        generator=describe_generator(config.base),
        invocations=tuple(invocations),
        mean_run_wall_s=statistics.fmean(walls) if walls else None,
    )
    write_summary(config.out / "summary.md", groups, info)
    plot_success_rate(groups, config.out / "success_rate.png")
    plot_time_ratio(rows, config.modes, config.speeds, config.out / "time_ratio.png")
    return groups
