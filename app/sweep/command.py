"""``agv bench fields``: its arguments, their checks (exit 2 with one line) and the run."""

from __future__ import annotations

import argparse
import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

from agv_core.planning.budget import BUDGETS
from agv_core.sensing.lidar import MAX_SEED
from agv_core.sim.fields import FieldSpec, FieldSpecError
from agv_core.sim.limits import LIMITS
from app.messages import one_line, say

if TYPE_CHECKING:
    from app.sweep.engine import SweepConfig

PROG = "agv bench fields"
MODES = ("variable", "constant", "static")  # static: variable speed, no motion tracking
MAX_WORKERS = 64
MAX_FIELDS = 100_000
CLUSTER_INSTALL = "pip install -e '.[cluster]' (in a checkout) or pip install 'agv-mpc[cluster]'"
# FieldSpec field -> (option, help); the defaults come from FieldSpec.
GENERATOR_OPTIONS = {
    "corridor_length": ("--length", "corridor length [m]"),
    "corridor_width": ("--width", "corridor width [m]"),
    "density": ("--density", "obstacles per 1000 m^2 of the obstacle zone"),
    "size_min": ("--size-min", "smallest obstacle size [m]"),
    "size_max": ("--size-max", "largest obstacle size [m]"),
    "start_clear": ("--start-clear", "obstacle-free length after the start [m]"),
    "goal_clear": ("--goal-clear", "obstacle-free length before the goal [m]"),
    "stop_room": (
        "--stop-room",
        "if > 0: the start-free length is at least the distance to brake to rest from the "
        "start speed plus this [m], the corridor growing by as much",
    ),
    "goal_tolerance": ("--goal-tolerance", "reach radius of the goal [m]"),
    "lidar_noise_std": ("--lidar-noise-std", "LIDAR range noise, standard deviation [m]"),
    "lidar_dropout": ("--lidar-dropout", "share of LIDAR rays that return nothing"),
    "moving_share": ("--moving-share", "share of the obstacles that move"),
    "moving_speed_min": ("--moving-speed-min", "slowest moving obstacle [m/s]"),
    "moving_speed_max": ("--moving-speed-max", "fastest moving obstacle [m/s]"),
}
DEFAULT_SPEEDS = "10,15,20,25"


@dataclass(frozen=True)
class Preset:
    """A named kind of field: generator settings (FieldSpec fields) and start speeds, each
    replaced by the option given on the command line. docs/benchmark.md has their rates."""

    about: str
    speeds: str
    generator: Mapping[str, float]


PRESETS = {
    "dense": Preset(
        "obstacles close together, beyond the distance the truck needs to stop from its "
        "start speed: steering alone fails half the runs at 20 m/s",
        "15,20,25,29",
        {"density": 30.0, "stop_room": 5.0},
    ),
    "noisy": Preset(
        "fields twice as dense as the default, seen by a LIDAR with 0.3 m range noise and "
        "a tenth of its rays dropped",
        DEFAULT_SPEEDS,
        {"density": 4.0, "lidar_noise_std": 0.3, "lidar_dropout": 0.1},
    ),
    "moving": Preset(
        "fields twice as dense as the default where half the obstacles move at 2-8 m/s "
        "(run --modes variable,constant,static for the ablation without tracking)",
        "10,15,20",
        {"density": 4.0, "moving_share": 0.5, "moving_speed_min": 2.0, "moving_speed_max": 8.0},
    ),
}


class ArgumentError(ValueError):
    """A bad argument; the message starts with the option's name."""


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (no usage) and exit 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: {one_line(message)} (see {self.prog} --help)\n")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    default = FieldSpec()
    parser.add_argument(
        "--n",
        type=int,
        default=100,
        help="fields, each run at every speed in every mode (default: 100)",
    )
    parser.add_argument("--seed", type=int, default=0, help="the fields' seed (default: 0)")
    parser.add_argument(
        "--speeds",
        default=None,
        help=f"start speeds [m/s] (default: the preset's, or {DEFAULT_SPEEDS})",
    )
    parser.add_argument(
        "--preset",
        choices=sorted(PRESETS),
        default=None,
        help="a kind of field: "
        + "; ".join(f"{name}: {p.about} (speeds {p.speeds})" for name, p in PRESETS.items())
        + "; the options given replace the preset's",
    )
    parser.add_argument(
        "--modes",
        default="variable,constant",
        help="modes: variable, constant, or static (variable speed taking every scan as "
        "standing: no motion tracking) (default: variable,constant)",
    )
    parser.add_argument(
        "--workers", type=int, default=2, help="local worker processes (default: 2)"
    )
    parser.add_argument(
        "--out", type=Path, default=Path("results/sweep"), help="folder (default: results/sweep)"
    )
    parser.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="run on this Dask distributed scheduler instead of local processes "
        "(--workers is then ignored)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    parser.add_argument(
        "--budget",
        choices=BUDGETS,
        default="work",
        help="what caps the solves: 'work' counts IPOPT iterations, so the rows do not depend "
        "on the machine, its load or the workers (default); 'wall' counts wall-clock seconds",
    )
    parser.add_argument(
        "--planner",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a [planner] setting of every field (docs/scenarios.md), e.g. w_t=0.1 or "
        "solve_time_cap=10; repeatable",
    )
    for name, (option, text) in GENERATOR_OPTIONS.items():
        value = getattr(default, name)
        parser.add_argument(
            option,
            dest=name,
            type=float,
            default=None,
            metavar=option[2:].upper().replace("-", "_"),
            help=f"{text} (default: {value:g}, or the preset's)",
        )


def parse_speeds(text: str) -> tuple[float, ...]:
    speeds = []
    for item in text.split(","):
        try:
            speed = float(item)
        except ValueError:
            raise ArgumentError(f"--speeds: not a number: {item.strip()!r}") from None
        if not math.isfinite(speed) or speed <= 0:
            raise ArgumentError(f"--speeds: speeds must be > 0 m/s, got {item.strip()}")
        if speed > LIMITS.speed:
            raise ArgumentError(
                f"--speeds: at most {LIMITS.speed:g} m/s (the truck's U_max), got {item.strip()}"
            )
        speeds.append(speed)
    if len(set(speeds)) != len(speeds):
        raise ArgumentError(f"--speeds: a speed is listed twice: {text}")
    return tuple(speeds)


def parse_modes(text: str) -> tuple[str, ...]:
    modes = tuple(m.strip() for m in text.split(","))
    for mode in modes:
        if mode not in MODES:
            raise ArgumentError(f"--modes: unknown mode {mode!r} (choose from {', '.join(MODES)})")
    if len(set(modes)) != len(modes):
        raise ArgumentError(f"--modes: a mode is listed twice: {text}")
    return modes


def parse_overrides(items: list[str]) -> tuple[tuple[str, float | bool | str], ...]:
    """``KEY=VALUE`` items as planner overrides: true/false, a number, or else a name."""
    out = {}
    for item in items:
        key, equals, text = item.partition("=")
        if not equals or not key.strip():
            raise ArgumentError(f"--planner: expected KEY=VALUE, got {item!r}")
        text = text.strip().lower()
        if text in ("true", "false"):
            out[key.strip()] = text == "true"
            continue
        try:
            out[key.strip()] = float(text)
        except ValueError:
            out[key.strip()] = text  # a name (footprint=body); the scenario's checks judge it
    return tuple(sorted(out.items()))


def _preset(args: argparse.Namespace) -> Preset:
    name = getattr(args, "preset", None)
    return PRESETS[name] if name is not None else Preset("", DEFAULT_SPEEDS, {})


def generator_spec(args: argparse.Namespace) -> FieldSpec:
    """The fields' FieldSpec: each option given, else the preset's value, else the default."""
    preset, default = _preset(args), FieldSpec()
    values = {}
    for name in GENERATOR_OPTIONS:
        given = getattr(args, name, None)
        values[name] = (
            given if given is not None else preset.generator.get(name, getattr(default, name))
        )
    overrides = parse_overrides(args.planner)
    if args.budget != "work":
        overrides = tuple(sorted({**dict(overrides), "budget": args.budget}.items()))
    try:
        return FieldSpec(**values, planner_overrides=overrides)
    except FieldSpecError as exc:
        raise _argument_error(exc) from None


OTHER_OPTIONS = {"time_factor": "--length", "start_speed": "--speeds"}  # FieldSpec -> option


def _argument_error(exc: FieldSpecError, speed: float | None = None) -> ArgumentError:
    option = GENERATOR_OPTIONS.get(exc.name, (OTHER_OPTIONS.get(exc.name, "--planner"),))[0]
    at = f" (at {speed:g} m/s)" if speed is not None else ""
    return ArgumentError(f"{option}: {exc.problem}{at}")


def _check_speeds(base: FieldSpec, speeds: tuple[float, ...]) -> None:
    """The generator's settings hold at every start speed (time limit, ``stop_room``)."""
    for speed in speeds:
        try:
            replace(base, start_speed=speed)
        except FieldSpecError as exc:
            raise _argument_error(exc, speed) from None


def sweep_config(args: argparse.Namespace) -> SweepConfig:
    """The sweep the arguments ask for; raises ArgumentError naming a bad one."""
    if args.n < 1:
        raise ArgumentError(f"--n: must be a positive number of fields, got {args.n}")
    if args.n > MAX_FIELDS:
        raise ArgumentError(f"--n: at most {MAX_FIELDS} fields, got {args.n}")
    if not 0 <= args.seed <= MAX_SEED:
        raise ArgumentError(f"--seed: must be in [0, {MAX_SEED}], got {args.seed}")
    if args.workers < 1:
        raise ArgumentError(f"--workers: must be at least 1, got {args.workers}")
    if args.workers > MAX_WORKERS:
        raise ArgumentError(f"--workers: at most {MAX_WORKERS}, got {args.workers}")
    if args.scheduler is not None:
        _require_cluster_extra()
    speeds = parse_speeds(args.speeds if args.speeds is not None else _preset(args).speeds)
    modes = parse_modes(args.modes)
    base = generator_spec(args)
    _check_speeds(base, speeds)
    from app.sweep.engine import SweepConfig  # the simulator's imports, once the arguments are good

    return SweepConfig(
        n=args.n,
        seed=args.seed,
        speeds=speeds,
        modes=modes,
        out=args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        base=base,
        progress=not args.no_progress,
    )


def _require_cluster_extra() -> None:
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise ArgumentError(
            f"--scheduler: needs dask and distributed, which are not installed: {CLUSTER_INSTALL}"
        ) from None


def run(args: argparse.Namespace) -> int:
    """``agv bench fields``: exit 0 when every run is done, 2 on bad arguments.

    Ctrl-C and SIGTERM (``kill``) end the sweep within a second (``agv_core.interrupts``, exit
    130): the worker processes are terminated, so none outlives it; a rerun does the rest.
    """
    try:
        config = sweep_config(args)
    except ArgumentError as exc:
        say(PROG, exc)
        return 2
    from app.sweep.engine import SweepInputError, run_sweep
    from app.sweep.pools import SchedulerError
    from app.sweep.report import parting_line, table
    from app.sweep.results import ResultsError

    try:
        result = run_sweep(config)
    except SchedulerError as exc:
        say(PROG, f"--scheduler: {exc}")
        return 2
    except (SweepInputError, ResultsError) as exc:
        say(PROG, exc)
        return 2
    print(table(result.groups))
    print(parting_line(result.groups))
    print(f"ran {result.ran} runs in {result.elapsed_s / 60:.1f} min; results in {args.out}")
    return 0
