"""The ``myolearn`` command line."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from . import __version__


def _cmd_bench(args: argparse.Namespace) -> int:
    from .experiments import bench

    figures = bench.run_benchmarks(quick=args.quick, only=args.only or None, progress=not args.no_progress)
    print(bench.report(figures))
    if args.json:
        Path(args.json).write_text(json.dumps(bench.to_json(figures), indent=2) + "\n")
        print(f"wrote {args.json}")
    failed = [f.name for f in figures if f.passed is False]
    if failed:
        print(f"below target: {', '.join(failed)}", file=sys.stderr)
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from .experiments.core_demo import run_core_demo

    run_core_demo(rounds=args.rounds, seed=args.seed)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="myolearn",
        description="Real-time prediction and control learning for myoelectric prostheses.",
    )
    p.add_argument("--version", action="version", version=f"myolearn {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    b = sub.add_parser("bench", help="measure the learners' speed and memory (writes JSON with --json)",
                       description="Benchmarks of the learning core, each with an in-process baseline.")
    b.add_argument("--json", metavar="FILE", help="write the figures to FILE as JSON")
    b.add_argument("--quick", action="store_true", help="fewer, shorter repeats (a smoke run)")
    b.add_argument("--only", action="append", metavar="NAME", help="run only this figure (repeatable)")
    b.add_argument("--no-progress", action="store_true", help="no progress bar")
    b.set_defaults(func=_cmd_bench)

    d = sub.add_parser("demo", help="a short learning session on an embedded simulated task (no data needed)",
                       description="The 2011 actor-critic learning a reduced two-joint pose task.")
    d.add_argument("--rounds", type=int, default=8, help="training rounds of 75,000 steps (default 8)")
    d.add_argument("--seed", type=int, default=0)
    d.set_defaults(func=_cmd_demo)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except (ValueError, FileNotFoundError) as e:
        print(f"myolearn {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
