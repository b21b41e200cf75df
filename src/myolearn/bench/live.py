"""Benchmarks of live sessions (``myolearn bench``): each preset at its paper's rate, a press's latency, a soak.

* ``live_<preset>_p99_lateness``: the preset with its simulated subject at
  its paper's rate (2011: 200 Hz, 2013: 30 Hz, Vasan: 100 Hz) for a stretch
  of real time, recording every stream, in the lab configuration of the
  recording benchmark (the loop pinned to the last CPU, SCHED_FIFO where
  permitted, spinning the last 3.5 ms before each deadline; the recorder's
  writer on the other CPU): the p99 start lateness, with the overruns, the
  overruns right after a late wait (``late_wait_overruns``: the machine's,
  not the step's) and the loop's CPU fraction beside it.
* ``live_press_latency_200hz``: a button box's presses (an LSL marker
  stream on this machine) to the learner of ``pilarski2011/human`` at 200
  Hz: from the marker's send time to the step that gives it to the reward
  (the same monotonic clock), median and max over the presses; the target
  is one period (5 ms).
* ``live_save_request_p99``: ``pilarski2011/goal`` at 200 Hz (its 177 MiB of weights, resident) in the
  lab configuration, asked for a checkpoint every 3 s and three times in one step (a burst): the loop's
  time in the :class:`~myolearn.runtime.saver.Saver` on each step it works (the request's small states,
  each slice of the weights, the job to the writer), p99 over those steps; the target is 0.2 ms.
* ``live_soak_rss_growth``: ``pilarski2013/direct-w-predictive`` at 30 Hz
  for ten minutes with recording and LSL publishing, in a fresh process:
  the resident memory's growth after the first minute (target: at most 5
  MB), with the overruns and ``late_wait_overruns``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from pathlib import Path
from typing import Any

import numpy as np

from ..papers import PRESETS
from .core import Figure

__all__ = ["bench_preset", "bench_press_latency", "bench_save", "bench_soak", "LAB_LOOP"]


def _lab_loop(rate: float) -> dict[str, Any]:
    """The recording benchmark's lab configuration (pinned, SCHED_FIFO, a 3.5 ms spin) at ``rate``."""
    cpu = max(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    return {"realtime": True, "cpu": cpu, "spin": min(0.0035, 0.5 / rate), "watchdog_periods": 50.0}


LAB_LOOP = _lab_loop(200.0)


def _quiet_run(cfg: dict[str, Any], hooks=()):
    import warnings

    from ..live.assembly import run_live

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # SCHED_FIFO refused where unprivileged: said in details
        return run_live(cfg, hooks=list(hooks), echo=lambda s: None)


def bench_preset(name: str, seconds: float) -> Figure:
    """One preset at its rate with recording on (see the module docstring)."""
    p = PRESETS[name]
    with tempfile.TemporaryDirectory(prefix="myolearn-bench-") as tmp:
        cfg = {
            "preset": name,
            "duration": seconds,
            "console": {"enabled": False},
            "loop": _lab_loop(p.rate),
            "record": {"path": str(Path(tmp) / "rec")},
        }
        r = _quiet_run(cfg)
        s = r.summary
        size = sum(f.stat().st_size for f in (Path(tmp) / "rec").rglob("*") if f.is_file())
    return Figure(
        f"live_{name.replace('/', '_')}_p99_lateness",
        "ms",
        s["lateness_p99_ms"],
        s["lateness_p50_ms"],
        s["lateness_max_ms"],
        target=1.0,
        higher_is_better=False,
        details={
            "preset": name,
            "rate_hz": p.rate,
            "seconds": seconds,
            "steps": s["steps"],
            "overruns": s["overruns"],
            "late_wait_overruns": s["late_wait_overruns"],
            "missed": s["missed"],
            "cpu_fraction": s["cpu_fraction"],
            "realtime": s["realtime"],
            "stopped_by": r.stopped_by,
            "recorded_bytes": size,
            "min_is": "p50 lateness",
            "loop": cfg["loop"],
        },
    )


def bench_press_latency(presses: int) -> Figure:
    """Presses from an LSL marker stream to the learner at 200 Hz (see the module docstring)."""
    import pylsl

    from ..runtime.live.base import Hook

    name = f"myolearn-bench-buttons-{uuid.uuid4().hex[:8]}"
    outlet = pylsl.StreamOutlet(pylsl.StreamInfo(name, "Markers", 1, 0.0, "string", name))
    ready = threading.Event()

    class Ready(Hook):  # begun after the marker hook: its inlet is open
        def begin(self, info):
            ready.set()

    def press():
        if not ready.wait(120):
            return
        rng = np.random.default_rng(0)
        for k in range(presses):
            time.sleep(0.05 + 0.05 * rng.random())  # presses at random phases of the 5 ms period
            outlet.push_sample(["+" if k % 2 else "-"])

    th = threading.Thread(target=press, daemon=True)
    th.start()
    seconds = 2.0 + presses * 0.1 + 2.0
    cfg = {
        "preset": "pilarski2011/human",
        "duration": seconds,
        "console": {"enabled": False},
        "loop": _lab_loop(200.0),
        "reward": {"kind": "human", "markers": {"name": name, "type": None}},
    }
    r = _quiet_run(cfg, hooks=[Ready()])
    th.join()
    nan = float("nan")
    lat = r.summary.get("press_latency_ms", {})
    n = lat.get("n", 0)
    return Figure(
        "live_press_latency_200hz",
        "ms",
        lat.get("median", nan),
        lat.get("min", nan),
        lat.get("max", nan),
        target=5.0,
        higher_is_better=False,
        details={
            "presses_sent": presses,
            "presses_received": n,
            "period_ms": 5.0,
            "overruns": r.summary["overruns"],
            "late_wait_overruns": r.summary["late_wait_overruns"],
            "max_is": "the largest latency; the target is one period",
        },
    )


def bench_save(seconds: float) -> Figure:
    """The loop's cost of the console's saves at 200 Hz (see the module docstring)."""
    from ..runtime.live.base import Command, Hook

    class Saves(Hook):  # a save every 3 s of session time, the second one a burst of three
        name = "saves"
        n = 0

        def step(self, t, values):
            self.n += 1

        def poll(self):
            if self.n % 600 != 300:
                return []
            return [Command("save", None)] * (3 if self.n == 900 else 1)

    with tempfile.TemporaryDirectory(prefix="myolearn-bench-") as tmp:
        cfg = {
            "preset": "pilarski2011/goal",
            "duration": seconds,
            "console": {"enabled": False},
            "loop": _lab_loop(200.0),
            "save": str(Path(tmp) / "ck.npz"),
        }
        r = _quiet_run(cfg, hooks=[Saves()])
    s = r.summary
    sv = s.get("saves", {})
    cost = sv.get("cost_ms", {})
    nan = float("nan")
    return Figure(
        "live_save_request_p99",
        "ms",
        cost.get("p99", nan),
        nan,
        cost.get("max", nan),
        target=0.2,
        higher_is_better=False,
        details={
            "preset": "pilarski2011/goal",
            "seconds": seconds,
            "saver": {k: v for k, v in sv.items() if k != "cost_ms"},
            "by_kind_ms": {k: v for k, v in cost.items() if isinstance(v, dict)},
            "steps_measured": cost.get("n", 0),
            "lateness_p99_ms": s["lateness_p99_ms"],
            "overruns": s["overruns"],
            "late_wait_overruns": s["late_wait_overruns"],
            "stopped_by": r.stopped_by,
            "median_is": "p99 of the loop's time in the saver over the steps it worked",
        },
    )


_SOAK = r"""
import json, os, sys, tempfile, warnings
from pathlib import Path
from myolearn.live.assembly import run_live
from myolearn.runtime.live.base import Hook

page = os.sysconf("SC_PAGE_SIZE")
rss = []

class Memory(Hook):
    def status(self, t, status):
        with open("/proc/self/statm") as f:
            rss.append((t, int(f.read().split()[1]) * page))

seconds, loop = float(sys.argv[1]), json.loads(sys.argv[2])
with tempfile.TemporaryDirectory(prefix="myolearn-soak-") as tmp, warnings.catch_warnings():
    warnings.simplefilter("ignore", RuntimeWarning)
    r = run_live({"preset": "pilarski2013/direct-w-predictive", "duration": seconds, "console": {"enabled": False},
                  "loop": loop, "record": {"path": str(Path(tmp) / "rec")},
                  "publish": {"name": f"myolearn-soak-{os.getpid()}"}}, hooks=[Memory()], echo=lambda s: None)
print(json.dumps({"summary": r.summary, "rss": rss}, default=str))
"""


def bench_soak(seconds: float) -> Figure:
    """Resident memory growth after the first minute of a long Direct W-Predictive session (module docstring)."""
    p = subprocess.run(
        [sys.executable, "-c", _SOAK, str(seconds), json.dumps(_lab_loop(30.0))],
        capture_output=True,
        text=True,
        timeout=seconds * 3 + 300,
    )
    if p.returncode != 0:
        raise RuntimeError(f"the soak run failed: {p.stderr.strip()[-2000:]}")
    out = json.loads(p.stdout.strip().splitlines()[-1])
    t, rss = np.array([x[0] for x in out["rss"]]), np.array([x[1] for x in out["rss"]]) / 2**20
    settle = min(60.0, seconds / 5)
    after = rss[t >= settle]
    growth = float(after[-1] - after[0]) if len(after) > 1 else float("nan")
    peak = float(after.max() - after[0]) if len(after) > 1 else float("nan")
    s = out["summary"]
    return Figure(
        "live_soak_rss_growth",
        "MB",
        growth,
        float(after.min() - after[0]),
        peak,
        target=5.0,
        higher_is_better=False,
        details={
            "preset": "pilarski2013/direct-w-predictive",
            "seconds": seconds,
            "settle_s": settle,
            "rss_start_mb": float(rss[0]),
            "rss_after_settle_mb": float(after[0]),
            "rss_end_mb": float(rss[-1]),
            "steps": s["steps"],
            "overruns": s["overruns"],
            "late_wait_overruns": s["late_wait_overruns"],
            "missed": s["missed"],
            "lateness_p99_ms": s["lateness_p99_ms"],
            "stopped_by": s["stopped_by"],
            "median_is": "growth from the end of the settling minute to the end; max: its peak",
        },
    )


def live_plan(quick: bool) -> list[tuple[str, Any]]:
    """The live sessions' figures (this module's and :mod:`~.bench_console`'s) for ``myolearn bench``."""

    def preset(name):
        return lambda: bench_preset(name, 3.0 if quick else 20.0)

    def console():
        from .console import bench_console

        return bench_console(3.0 if quick else 20.0, 2 if quick else 3)

    return [
        *((f"live_{n.replace('/', '_')}_p99_lateness", preset(n)) for n in PRESETS),
        ("live_press_latency_200hz", lambda: bench_press_latency(10 if quick else 60)),
        ("live_save_request_p99", lambda: bench_save(8.0 if quick else 20.0)),
        ("live_soak_rss_growth", lambda: bench_soak(60.0 if quick else 600.0)),
        ("console_200hz_p99_lateness_delta", console),
    ]
