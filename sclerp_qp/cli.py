"""The ``sclerp-qp`` command.

Every subcommand turns the package's input errors into one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from . import __version__
from .errors import SclerpQPError


def _bench_screw(args: argparse.Namespace) -> int:
    from .bench import screw

    screw.run(out_dir=args.out, quick=args.quick)
    return 0


def _bench_plan(args: argparse.Namespace) -> int:
    from .bench import plan

    plan.run(out_dir=args.out, cases=args.cases, quick=args.quick)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``sclerp-qp`` with all its subcommands."""
    parser = argparse.ArgumentParser(
        prog="sclerp-qp",
        description="ScLERP path planning for robot arms, each step a QP with hard joint limits.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    bench = sub.add_parser("bench", help="run a benchmark and write its table to results/")
    bench_sub = bench.add_subparsers(dest="bench", metavar="WHAT", required=True)
    b_screw = bench_sub.add_parser("screw", help="ScLERP poses per second against mink")
    b_screw.add_argument("--out", default="results", help="output folder (default: results)")
    b_screw.add_argument("--quick", action="store_true", help="fewer repetitions")
    b_screw.set_defaults(func=_bench_screw)
    b_plan = bench_sub.add_parser("plan", help="pinv, qp and a stock mink loop on random cases")
    b_plan.add_argument("--out", default="results", help="output folder (default: results)")
    b_plan.add_argument("--cases", type=int, default=100, help="cases per arm and set")
    b_plan.add_argument("--quick", action="store_true", help="a few cases, for a smoke test")
    b_plan.set_defaults(func=_bench_plan)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``sclerp-qp`` with ``argv`` (default: ``sys.argv[1:]``) and return the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 0
    try:
        return int(args.func(args))
    except SclerpQPError as exc:
        print(f"sclerp-qp: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
