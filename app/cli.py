"""The ``agv`` command line."""

from __future__ import annotations

import argparse
import sys


def _demo(_args: argparse.Namespace) -> int:
    from agv_core.vehicle.plant_validation import validate

    print("Driving the 14-DoF truck through the paper's plant manoeuvres (Figs. 7-12)...")
    print(validate().table())
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="agv",
        description="MPC planner with combined speed and steering control for an autonomous truck.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser(
        "demo",
        help="drive the 14-DoF plant through the paper's manoeuvres and compare with the paper",
    )
    demo.set_defaults(run=_demo)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
