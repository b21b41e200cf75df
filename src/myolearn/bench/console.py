"""The trainer's console's cost to the loop (``myolearn bench``): two Chromium pages streaming, and one frozen.

:func:`bench_console` runs the ``pilarski2011/human`` preset with its
simulated subject at 200 Hz in real time, in the lab configuration of the
recording benchmark (the loop pinned to the last CPU, SCHED_FIFO where
permitted, spinning the last 3.5 ms before each deadline: ``"loop": {"cpu":
N, "realtime": "auto", "spin": 0.0035}``), ``repeats`` times with the
console serving two Chromium pages that stream and draw (the arm, the
twelve plots) and ``repeats`` times without the console, interleaved in one
process; the console's server and Chromium run on the other CPU(s) (the
hook's ``cpus=``; Chromium inherits this process's affinity, set to the
other CPUs while it starts). The figure is the difference of the medians of
the runs' p99 start lateness (ms; the issue's target: at most 0.2 ms), and
its min and max are those of the differences of each interleaved pair.

A last run has one of its two pages frozen (its renderer process stopped
with SIGSTOP before the run starts, continued after): the loop must not
notice, and the server drops that page's frames and counts them
(``frozen``: its p99, overruns, the frozen page's and the live page's
frames sent and dropped).
"""

from __future__ import annotations

import contextlib
import os
import signal
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from .core import Figure

__all__ = ["bench_console", "CHROMIUM", "CHROMIUM_ARGS"]

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
_PRESET = "pilarski2011/human"


def _cpus() -> tuple[int | None, list[int] | None]:
    """(the loop's CPU, the others) where there are at least two CPUs, else (None, None)."""
    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    if len(cpus) < 2:
        return None, None
    return cpus[-1], cpus[:-1]


def _loop(cpu: int | None) -> dict[str, Any]:
    return {"cpu": cpu, "realtime": "auto", "spin": 0.0035, "watchdog_periods": 50.0}


def _run(seconds: float, cpu: int | None, hooks: list) -> dict[str, Any]:
    from ..live.assembly import run_live

    cfg = {"preset": _PRESET, "duration": seconds, "console": {"enabled": False}, "loop": _loop(cpu)}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        r = run_live(cfg, hooks=hooks, echo=lambda s: None)
    s = r.summary
    return {
        "p99_ms": s["lateness_p99_ms"],
        "p50_ms": s["lateness_p50_ms"],
        "max_ms": s["lateness_max_ms"],
        "overruns": s["overruns"],
        "late_wait_overruns": s["late_wait_overruns"],
        "missed": s["missed"],
        "steps": s["steps"],
        "realtime": s["realtime"],
        "cpu_fraction": s["cpu_fraction"],
        "stopped_by": r.stopped_by,
    }


def _children(pid: int) -> dict[int, list[int]]:
    """ppid -> pids of every process (Linux /proc)."""
    out: dict[int, list[int]] = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        out.setdefault(ppid, []).append(int(d.name))
    return out


def _renderers() -> set[int]:
    """The Chromium renderer processes descended from this process."""
    kids, found, todo = _children(os.getpid()), set(), [os.getpid()]
    while todo:
        for c in kids.get(todo.pop(), []):
            todo.append(c)
            try:
                if b"--type=renderer" in Path(f"/proc/{c}/cmdline").read_bytes():
                    found.add(c)
            except OSError:
                pass
    return found


class _Pages:
    """Chromium (through Playwright) on the CPUs ``cpus``, and the console pages it opens."""

    def __init__(self, cpus: list[int] | None) -> None:
        if not CHROMIUM.exists():
            raise RuntimeError(f"the console benchmark needs Chromium at {CHROMIUM} (apt-get install chromium)")
        try:
            from playwright.sync_api import sync_playwright
        except ImportError as e:
            raise RuntimeError("the console benchmark needs Playwright for Python (pip install playwright)") from e
        before = os.sched_getaffinity(0) if cpus else None
        try:
            if cpus:
                os.sched_setaffinity(0, cpus)  # the driver and Chromium inherit it
            self._pw = sync_playwright().start()
            self.browser = self._pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        finally:
            if before is not None:
                os.sched_setaffinity(0, before)
        self.contexts: list = []

    def open(self, url: str) -> tuple[Any, set[int]]:
        """A page of ``url`` in a context of its own, once it has the server's hello; and its renderer(s)."""
        before = _renderers()
        ctx = self.browser.new_context(viewport={"width": 1400, "height": 1000})
        self.contexts.append(ctx)
        page = ctx.new_page()
        r = page.goto(url)
        if r is None or r.status != 200:
            raise RuntimeError(f"the console page did not load ({None if r is None else r.status})")
        page.wait_for_function("() => window.__console && window.__console.hello", timeout=60_000)
        return page, _renderers() - before

    def close_pages(self) -> None:
        for ctx in self.contexts:
            with contextlib.suppress(Exception):
                ctx.close()
        self.contexts = []

    def close(self) -> None:
        self.close_pages()
        with contextlib.suppress(Exception):
            self.browser.close()
        with contextlib.suppress(Exception):
            self._pw.stop()


def _console_run(
    pages: _Pages, seconds: float, cpu: int | None, others: list[int] | None, freeze: bool = False
) -> dict[str, Any]:
    """One run with the console and two pages (``freeze``: the second page's renderer stopped meanwhile)."""
    from ..web import ConsoleHook

    hook = ConsoleHook(cpus=others)
    stopped: set[int] = set()
    try:
        url = hook.start()
        opened = [pages.open(url) for _ in range(2)]
        if freeze:
            stopped = opened[1][1]
            if not stopped:
                raise RuntimeError("could not find the second page's renderer process to freeze")
            for pid in stopped:
                os.kill(pid, signal.SIGSTOP)
        out = _run(seconds, cpu, [hook])
        stats = hook.stats()
    finally:
        for pid in stopped:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGCONT)
        hook.close()
    server = stats.get("server") or {}
    clients = sorted(server.get("clients", []) + server.get("closed_clients", []), key=lambda c: c["id"])
    out.update(
        pages=[{k: c[k] for k in ("sent_frames", "dropped_frames", "dropped_notes", "queued")} for c in clients],
        frames=server.get("frames"),
        dropped_frames=server.get("dropped_frames"),
        dropped_notes=server.get("dropped_notes"),
        refused=server.get("bad_total"),
        ws_refused=server.get("ws_refused"),
        rows_dropped=stats.get("rows_dropped"),
        messages_dropped=stats.get("messages_dropped"),
    )
    if not freeze:  # both pages drew what they got
        out["page_frames"] = [p.evaluate("() => window.__console.frames") for p, _ in opened]
    else:
        out["page_frames"] = [opened[0][0].evaluate("() => window.__console.frames"), None]
        out["frozen_renderers"] = sorted(stopped)
    pages.close_pages()
    return out


def bench_console(seconds: float, repeats: int) -> Figure:
    """The loop's p99 lateness with the console and two pages, against without (see the module docstring)."""
    cpu, others = _cpus()
    pages = _Pages(others)
    with_console, without = [], []
    try:
        _run(min(seconds, 2.0), cpu, [])  # warm: compiled kernels and the first session's imports
        for _ in range(repeats):
            with_console.append(_console_run(pages, seconds, cpu, others))
            without.append(_run(seconds, cpu, []))
        frozen = _console_run(pages, seconds, cpu, others, freeze=True)
    finally:
        pages.close()
    a = np.array([r["p99_ms"] for r in with_console])
    b = np.array([r["p99_ms"] for r in without])
    diff = a - b
    return Figure(
        "console_200hz_p99_lateness_delta",
        "ms",
        float(np.median(a) - np.median(b)),
        float(diff.min()),
        float(diff.max()),
        target=0.2,
        higher_is_better=False,
        baseline={"name": "the same run without the console (p99 lateness, ms, median)", "median": float(np.median(b))},
        details={
            "preset": _PRESET,
            "rate_hz": 200.0,
            "seconds": seconds,
            "repeats": repeats,
            "loop": _loop(cpu),
            "console_and_chromium_cpus": others,
            "median_is": "median p99 with the console and two pages - median p99 without",
            "min_is": "the smallest difference of an interleaved pair",
            "max_is": "the largest difference of an interleaved pair",
            "p99_ms_with_console": a.tolist(),
            "p99_ms_without": b.tolist(),
            "overruns_with_console": [r["overruns"] for r in with_console],
            "overruns_without": [r["overruns"] for r in without],
            "late_wait_overruns_with_console": [r["late_wait_overruns"] for r in with_console],
            "late_wait_overruns_without": [r["late_wait_overruns"] for r in without],
            "dropped_frames": [r["dropped_frames"] for r in with_console],
            "refused": [r["refused"] for r in with_console],
            "runs_with_console": with_console,
            "runs_without": without,
            "frozen": frozen,
            "when": time.strftime("%Y-%m-%d %H:%M:%S"),
        },
    )
