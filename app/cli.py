"""The ``agv`` command line."""

from __future__ import annotations

import argparse
import multiprocessing
import multiprocessing.util
import os
import sys
from pathlib import Path
from typing import NoReturn

from agv_core.interrupts import install as install_interrupts
from agv_core.planning.budget import BUDGETS
from app.messages import say
from app.sweep.command import OneLineParser


def _demo(_args: argparse.Namespace) -> int:
    from agv_core.plant.validation import validate

    print("Driving the 14-DoF truck through the paper's plant manoeuvres (Figs. 7-12)...")
    print(validate().table())
    return 0


def _simulate(args: argparse.Namespace) -> int:
    from agv_core.sim.scenario import ScenarioError, load

    try:
        scenario = load(args.scenario)
    except ScenarioError as exc:
        say("agv simulate", exc)
        return 2
    from app.simulate import OutputError, simulate  # CasADi, once the input is good

    if args.budget is not None:
        scenario = scenario.with_planner(budget=args.budget)
    modes = ["variable", "constant"] if args.mode == "both" else [args.mode]
    bar = not args.quiet and sys.stderr.isatty()
    try:
        summaries = simulate(scenario, modes, args.out, bar=bar, report=not args.quiet)
    except OutputError as exc:  # checked before the first solve
        say("agv simulate", f"--out: {exc}")
        return 2
    except OSError as exc:
        say("agv simulate", f"cannot write results: {exc}")
        return 2
    for mode, summary in summaries.items():
        goal = summary["time_to_goal_s"]
        arrival = f"reached the goal at {goal:.1f} s" if goal is not None else summary["outcome"]
        print(f"{mode}: {arrival}; results in {args.out / mode}")
    print(f"figures: {args.out / 'figures.png'}")
    return 0


def _serve(args: argparse.Namespace) -> int:
    from agv_core.sim.scenario import ScenarioError
    from app.exposure import ServeError
    from app.server import serve

    try:
        serve(
            args.scenario,
            args.host,
            args.port,
            args.mode,
            args.budget,
            tuple(args.allow_origin),
            args.share,
        )
    except (ScenarioError, ServeError) as exc:
        say("agv serve", exc)
        return 2
    return 0


def _bench_fields(args: argparse.Namespace) -> int:
    from app.sweep.command import run

    return run(args)


def _add_bench(sub: argparse._SubParsersAction) -> None:
    from app.sweep.command import add_arguments

    bench = sub.add_parser("bench", help="benchmarks over many runs (see docs/benchmark.md)")
    kinds = bench.add_subparsers(dest="bench", required=True, parser_class=OneLineParser)
    fields = kinds.add_parser(
        "fields",
        help="success rates of both modes over seeded random obstacle fields",
        description="Generate N seeded random obstacle fields, run each at every start speed in "
        "every mode (local processes, or a Dask cluster with --scheduler), append one row per "
        "run to OUT/results.csv, then write OUT/summary.md, OUT/success_rate.png and "
        "OUT/time_ratio.png. A rerun with the same arguments skips the runs already in "
        "results.csv. Exit status: 0 when every run is done, 2 on bad arguments or an "
        "unreachable scheduler, 1 on an internal error.",
    )
    add_arguments(fields)
    fields.set_defaults(run=_bench_fields)


def _import_commonroad(args: argparse.Namespace) -> int:
    from app.importers.commonroad import ConversionError, convert_file

    try:
        converted = convert_file(args.file, args.out, problem=args.problem, frozen=args.frozen)
    except ConversionError as exc:
        say("agv import commonroad", exc)
        return 2
    print(f"{args.out}: {converted.summary}")
    return 0


def _add_import(sub: argparse._SubParsersAction) -> None:
    imp = sub.add_parser("import", help="convert a scenario of another format into a scenario file")
    kinds = imp.add_subparsers(dest="kind", required=True, parser_class=OneLineParser)
    cr = kinds.add_parser(
        "commonroad",
        help="a CommonRoad XML scenario (needs the commonroad extra)",
        description="Convert one planning problem of a CommonRoad XML scenario into a scenario "
        "file: the road's outline as thin obstacle strips, static obstacles and the initial "
        "occupancy of dynamic ones, moving at their initial velocity, as obstacles, the start "
        "and the goal from the planning problem (docs/scenarios.md, 'Importing CommonRoad "
        "scenarios'). Needs commonroad-io: "
        "pip install -e '.[commonroad]'. Exit status: 0 when the file is written, 2 on bad "
        "input (nothing is written), 1 on an internal error.",
    )
    cr.add_argument(
        "file", type=Path, metavar="FILE.xml", help="CommonRoad scenario (XML, format 2020a)"
    )
    cr.add_argument(
        "--problem",
        type=int,
        default=None,
        metavar="ID",
        help="the planning problem to convert (default: the one of the lowest id)",
    )
    cr.add_argument(
        "--out",
        type=Path,
        required=True,
        metavar="FILE.toml",
        help="scenario file to write (TOML; an existing file is replaced)",
    )
    cr.add_argument(
        "--frozen",
        action="store_true",
        help="dynamic obstacles stand at their initial occupancy (default: they move at their "
        "initial velocity)",
    )
    cr.set_defaults(run=_import_commonroad)


def add_budget_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--budget",
        choices=BUDGETS,
        default=None,
        help="what caps the solves: 'work' counts IPOPT iterations (the same result on any "
        "machine), 'wall' counts wall-clock seconds (real-time effects; results depend on the "
        "machine's load). Default: the scenario's [planner] budget, else work",
    )


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("agv-mpc")
    except PackageNotFoundError:
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="agv",
        description="MPC planner with combined speed and steering control for an autonomous truck.",
    )
    parser.add_argument("--version", action="version", version=f"agv {_version()}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    demo = sub.add_parser(
        "demo",
        help="drive the 14-DoF plant through the paper's manoeuvres and compare with the paper",
    )
    demo.set_defaults(run=_demo)
    sim = sub.add_parser(
        "simulate",
        help="run a scenario headless and write summary.json, trace.csv and figures",
        description="Run a scenario file through the closed loop (14-DoF plant, LIDAR, planner) "
        "in one or both modes. Writes OUT/<mode>/summary.json, OUT/<mode>/trace.csv and "
        "OUT/figures.png. Exit status: 0 when the run completed (whatever its outcome), "
        "2 on bad input, 1 on an internal error.",
    )
    sim.add_argument("scenario", type=Path, help="scenario file (TOML, see docs/scenarios.md)")
    sim.add_argument(
        "--mode",
        choices=("variable", "constant", "both"),
        default="both",
        help="variable speed (the paper), constant speed (the baseline) or both",
    )
    sim.add_argument(
        "--out",
        type=Path,
        default=Path("out"),
        help="output folder (default: out); an earlier run's results in it are replaced",
    )
    sim.add_argument(
        "--quiet",
        action="store_true",
        help="nothing on stderr but errors (by default a progress bar on a terminal and one "
        "line per mode when it ends)",
    )
    add_budget_argument(sim)
    sim.set_defaults(run=_simulate)
    srv = sub.add_parser(
        "serve",
        help="start the web planner (live 3D scene, sliders, draggable obstacles)",
        description="Start the web planner on a scenario (default: the paper-like "
        "assets/scenarios/paper_s1.toml) and print its URL. Binds 127.0.0.1 unless --host says "
        "otherwise; the planner has no authentication. What it exposes: docs/web.md. Exit "
        "status 2 on bad input.",
    )
    srv.add_argument("scenario", type=Path, nargs="?", help="scenario file (TOML)")
    srv.add_argument(
        "--host", default="127.0.0.1", help="address to listen on (default: 127.0.0.1)"
    )
    srv.add_argument(
        "--port", type=int, default=8080, help="port (default: 8080; 0 picks a free one)"
    )
    srv.add_argument(
        "--mode",
        choices=("variable", "constant"),
        default="variable",
        help="variable speed (the paper) or constant speed (the baseline)",
    )
    add_budget_argument(srv)
    srv.add_argument(
        "--allow-origin",
        action="append",
        default=[],
        metavar="ORIGIN",
        help="also accept browser pages from ORIGIN (http://HOST:PORT), e.g. the name this "
        "machine has on the network; repeatable (default: only the server's own address)",
    )
    srv.add_argument(
        "--share",
        action="store_true",
        help="show viser's share button and let a tab open a public share URL (default: off)",
    )
    srv.set_defaults(run=_serve)
    _add_bench(sub)
    _add_import(sub)
    return parser


def _exit_now(status: int) -> NoReturn:
    """Exit without the interpreter's teardown (over a second for CasADi's and SciPy's modules):
    every ``finally`` has run by now, so the results on disk are whole."""
    for child in multiprocessing.active_children():  # background compiles, solver workers
        child.terminate()
    # what the interpreter's exit would do for multiprocessing: join the children and release
    # their queues' semaphores, which the resource tracker would otherwise report as leaked
    multiprocessing.util._exit_function()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)


def main(argv: list[str] | None = None) -> int:
    """Run one command. Ctrl-C or SIGTERM stops it: exit 130 with one line."""
    args = build_parser().parse_args(argv)
    install_interrupts()
    try:
        return args.run(args)
    except KeyboardInterrupt:
        print(f"agv {args.command}: interrupted", file=sys.stderr)
        _exit_now(130)
    except Exception as exc:  # an internal error: say so in one line, exit 1
        say("agv", f"internal error: {type(exc).__name__}: {exc}")
        return 1


if __name__ == "__main__":
    sys.exit(main())
