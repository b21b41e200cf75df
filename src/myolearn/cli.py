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


EXPERIMENTS = ("pilarski2011", "pilarski2013", "vasan2017")


def _experiment(name: str):
    """(config class, run function) of an experiment, imported on demand."""
    if name == "pilarski2013":
        from .experiments.pilarski2013 import Config2013, run_2013

        return Config2013, run_2013
    if name == "pilarski2011":
        from .experiments.pilarski2011 import Config2011, run_2011

        return Config2011, run_2011
    if name == "vasan2017":
        from .experiments.vasan2017 import ConfigVasan, run_vasan

        return ConfigVasan, run_vasan
    raise ValueError(f"unknown experiment {name!r}; choose one of {', '.join(EXPERIMENTS)}")


def _config(args: argparse.Namespace, cls):
    import dataclasses

    if args.config:
        path = Path(args.config)
        if not path.exists():
            raise FileNotFoundError(f"{path}: no such configuration file")
        try:
            raw = json.loads(path.read_text())
        except json.JSONDecodeError as e:
            raise ValueError(f"{path}: not valid JSON ({e})") from e
        exp = raw.pop("experiment", args.name)
        if exp != args.name:
            raise ValueError(f"{path} configures {exp!r}, not {args.name!r}")
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(raw) - known)
        if unknown:
            raise ValueError(f"{path}: unknown key(s) {unknown} for {args.name}; known: {sorted(known)}")
        cfg = cls(**raw)
    else:
        cfg = cls.quick() if args.quick else cls()
    updates = {}
    if args.seed is not None:
        updates["seed"] = args.seed
    if args.trials is not None:
        if args.trials < 1:
            raise ValueError("--trials must be at least 1")
        updates["trials"] = args.trials
    if args.data is not None:
        if not Path(args.data).is_dir():
            raise FileNotFoundError(f"--data {args.data}: no such folder")
        updates["data"] = str(args.data)
    return dataclasses.replace(cfg, **updates)


def _cmd_replicate(args: argparse.Namespace) -> int:
    import time

    cls, run = _experiment(args.name)
    cfg = _config(args, cls)
    out = Path(args.out) if args.out else Path("runs") / f"{args.name}-{time.strftime('%Y%m%d-%H%M%S')}"
    t0 = time.time()
    run(cfg, out, progress=not args.no_progress)
    print(f"report: {out / 'report.html'}  ({time.time() - t0:.0f} s)")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    args.name = "pilarski2013"
    args.config = None
    args.data = None
    return _cmd_replicate(args)


def _cmd_live(args: argparse.Namespace) -> int:
    from .experiments.live import run_live

    run_live(args.config)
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

    r = sub.add_parser("replicate", help="run a paper's protocol and write a report",
                       description="Run one of the papers' experiments and write report.html, the figures, "
                                   "metrics.json and config.json into the run folder.")
    r.add_argument("name", choices=EXPERIMENTS, metavar="NAME", help=f"one of {', '.join(EXPERIMENTS)}")
    r.add_argument("--quick", action="store_true", help="shorter phases and fewer trials")
    r.add_argument("--data", metavar="DIR", help="the shared recordings folder (real EMG instead of simulated)")
    r.add_argument("--out", metavar="DIR", help="run folder (default runs/NAME-TIME)")
    r.add_argument("--seed", type=int, help="random seed")
    r.add_argument("--trials", type=int, help="number of trials")
    r.add_argument("--config", metavar="FILE", help="a config.json from an earlier run, to rerun it")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.set_defaults(func=_cmd_replicate)

    lv = sub.add_parser("live", help="run a learner on EMG and an arm at a fixed rate (see experiments/live.py)",
                        description="Compose an input (LSL, playback, simulated subject), an arm (simulated or "
                                    "Dynamixel), the 2011 learner, rewards and recording from a JSON config, and "
                                    "run them at a fixed rate; Ctrl-C or SIGTERM stops safely.")
    lv.add_argument("--config", required=True, metavar="FILE", help="the JSON configuration")
    lv.set_defaults(func=_cmd_live)

    d = sub.add_parser("demo", help="the 2013 comparison on the embedded simulated subject (no data needed)",
                       description="Pilarski, Dick and Sutton 2013: five wrist controllers, online and offline.")
    d.add_argument("--quick", action="store_true", help="shorter phases and fewer trials")
    d.add_argument("--out", metavar="DIR", help="run folder (default runs/pilarski2013-TIME)")
    d.add_argument("--seed", type=int, help="random seed")
    d.add_argument("--trials", type=int, help="number of trials (default 4, as in the paper)")
    d.add_argument("--no-progress", action="store_true", help="no progress bar")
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
    except (ValueError, FileNotFoundError, FileExistsError, TimeoutError) as e:
        print(f"myolearn {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
