"""A fixed-rate loop for live learning (30-1000 Hz), with a watchdog.

Step ``k`` is due at ``t0 + k * period`` on a monotonic clock: deadlines are
absolute, so the rate does not drift however long the loop runs. Each step's
latency (its own run time) and lateness (how late it started) are kept for
statistics (p50, p99, max).

Overruns: a step that ends after the next deadline is an overrun. The
documented policy (``overrun="skip"``, the default) starts the next step at
once and, if whole periods were missed, skips their deadlines (counted in
``missed``) instead of bursting to catch up, so the loop never runs faster
than its rate; ``overrun="catch_up"`` runs every missed step back to back.

Threads: while it runs the loop lowers the interpreter's thread switch
interval (see :meth:`FixedRateLoop.run`).

Scheduling: with ``realtime=True`` the thread running the loop asks Linux
for the SCHED_FIFO real-time policy (priority ``rt_priority``) for the
run, as real-time control loops are usually run, so that no ordinary
process (a recorder's writer, a browser, a compiler) can delay a step.
It needs root, CAP_SYS_NICE or an ``rtprio`` limit (``ulimit -r``); where it
is not permitted the loop warns and runs with the ordinary policy
(:attr:`LoopStats.realtime` says which). A SCHED_FIFO thread that never
sleeps would starve its core; the loop sleeps to each deadline and the
kernel keeps 5 % of each core for others (``sched_rt_runtime_us``).

CPU: ``cpu=N`` pins the loop's thread to CPU N for the run (Linux), so that
work placed elsewhere (a recorder's writer given the other CPUs, see
:class:`myolearn.io.bag.Recorder`) never shares its CPU. On this project's
2-CPU virtual machine, recording a camera, that cut the p99 lateness from
1.5-2.1 ms to 0.2-1.0 ms (0.2-0.4 ms with ``realtime=True``).

Watchdog: if a step overruns its deadline by more than ``watchdog_periods``
periods, or an input has not been fed for longer than ``stall_timeout``
seconds (inputs call :meth:`FixedRateLoop.feed`), the loop calls
``on_stop(reason)`` (which must command zero velocity) and stops, reporting
the reason in :attr:`LoopStats.stopped_by`.
"""

from __future__ import annotations

import gc
import os
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

__all__ = ["FixedRateLoop", "LoopStats"]


@dataclass
class LoopStats:
    """What a run of the loop measured (times in seconds)."""

    rate: float
    realtime: bool = False
    steps: int = 0
    overruns: int = 0
    missed: int = 0
    stopped_by: str | None = None
    latency: list[float] = field(default_factory=list)
    lateness: list[float] = field(default_factory=list)

    def summary(self) -> dict[str, float | int | str | None]:
        """p50, p99 and max of latency and lateness (ms), with the counts."""
        out: dict[str, float | int | str | None] = {"rate_hz": self.rate, "realtime": self.realtime,
                                                    "steps": self.steps,
                                                    "overruns": self.overruns, "missed": self.missed,
                                                    "stopped_by": self.stopped_by}
        for name, xs in (("latency", self.latency), ("lateness", self.lateness)):
            a = np.asarray(xs) * 1e3
            for q, v in (("p50", 50), ("p99", 99)):
                out[f"{name}_{q}_ms"] = float(np.percentile(a, v)) if a.size else None
            out[f"{name}_max_ms"] = float(a.max()) if a.size else None
        return out


class FixedRateLoop:
    """Call ``step(k)`` at ``rate`` Hz (see the module docstring).

    Parameters
    ----------
    rate : steps per second (0 < rate <= 10,000).
    step : called with the step number; return False to stop the loop.
    on_stop : called once with the reason when the watchdog stops the loop
        (``"overrun"`` or ``"stall"``); it must bring the arm to rest.
    overrun : ``"skip"`` or ``"catch_up"``.
    watchdog_periods : an overrun by more than this many periods stops the loop.
    stall_timeout : seconds without :meth:`feed` before the loop stops (None: off).
    realtime : run under SCHED_FIFO at ``rt_priority`` (1-99) if permitted (see the module docstring).
    cpu : pin the loop's thread to this CPU while it runs (None: wherever the kernel puts it).
    clock, sleep : the time source and sleeper (monotonic; injectable for tests).
    """

    def __init__(self, rate: float, step: Callable[[int], bool | None], *,
                 on_stop: Callable[[str], None] | None = None, overrun: str = "skip",
                 watchdog_periods: float = 3.0, stall_timeout: float | None = None,
                 clock: Callable[[], float] = time.monotonic, sleep: Callable[[float], None] = time.sleep,
                 keep: int = 1_000_000, realtime: bool = False, rt_priority: int = 50,
                 cpu: int | None = None) -> None:
        if not 0 < rate <= 10_000:
            raise ValueError(f"rate must be in (0, 10000] Hz, got {rate}")
        if overrun not in ("skip", "catch_up"):
            raise ValueError(f"overrun must be 'skip' or 'catch_up', got {overrun!r}")
        if watchdog_periods <= 0:
            raise ValueError(f"watchdog_periods must be > 0, got {watchdog_periods}")
        if not 1 <= int(rt_priority) <= 99:
            raise ValueError(f"rt_priority must be in 1-99, got {rt_priority}")
        self.realtime, self.rt_priority = bool(realtime), int(rt_priority)
        if cpu is not None:
            if not hasattr(os, "sched_setaffinity"):
                raise ValueError("cpu: this platform cannot pin a thread to a CPU")
            if cpu not in os.sched_getaffinity(0):
                raise ValueError(f"cpu must be one of the CPUs available here {sorted(os.sched_getaffinity(0))}, "
                                 f"got {cpu}")
        self.cpu = cpu
        self.rate, self.period = float(rate), 1.0 / float(rate)
        self.step, self.on_stop, self.overrun = step, on_stop, overrun
        self.watchdog_periods, self.stall_timeout = float(watchdog_periods), stall_timeout
        self.clock, self.sleep, self.keep = clock, sleep, int(keep)
        self._last_feed: float | None = None
        self._stop = False

    def feed(self) -> None:
        """An input arrived (resets the stall timer)."""
        self._last_feed = self.clock()

    def stop(self) -> None:
        """Ask the loop to stop after the current step (for signal handlers)."""
        self._stop = True

    def _halt(self, stats: LoopStats, reason: str) -> LoopStats:
        stats.stopped_by = reason
        if self.on_stop is not None:
            self.on_stop(reason)
        return stats

    def run(self, steps: int | None = None, duration: float | None = None) -> LoopStats:
        """Run ``steps`` steps or for ``duration`` seconds (or until ``step`` returns False or :meth:`stop`).

        While it runs, CPython's thread switch interval is lowered to a tenth
        of the period (at most 0.5 ms; the default is 5 ms), so that a
        background thread (a recorder's writer) cannot keep the loop waiting
        for the interpreter lock past its deadline, and the objects that
        exist at the start are frozen out of garbage collection
        (``gc.freeze``), so that a collection never scans the whole heap.
        """
        switch = sys.getswitchinterval()
        sys.setswitchinterval(min(switch, 0.0005, self.period / 10))
        gc.freeze()  # what exists now is never scanned again: collections stay short inside the loop
        policy = cpus = None
        try:
            if self.realtime:
                policy = self._enter_realtime()
            if self.cpu is not None:
                cpus = os.sched_getaffinity(0)
                os.sched_setaffinity(0, {self.cpu})  # this thread only
            return self._run(steps, duration, policy is not None)
        finally:
            if cpus is not None:
                os.sched_setaffinity(0, cpus)
            if policy is not None:
                os.sched_setscheduler(0, *policy)
            gc.unfreeze()
            sys.setswitchinterval(switch)

    def _enter_realtime(self) -> tuple[int, os.sched_param] | None:
        """Switch the calling thread to SCHED_FIFO; its previous policy, or None (with a warning) if refused."""
        try:
            before = (os.sched_getscheduler(0), os.sched_getparam(0))
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.rt_priority))
        except (AttributeError, OSError) as e:
            warnings.warn(f"realtime=True: SCHED_FIFO was refused ({e}); running with the ordinary policy "
                          "(needs root, CAP_SYS_NICE or an rtprio limit: ulimit -r)", RuntimeWarning, stacklevel=3)
            return None
        return before

    def _run(self, steps: int | None, duration: float | None, realtime: bool = False) -> LoopStats:
        stats = LoopStats(self.rate, realtime=realtime)
        t0 = self.clock()
        if self._last_feed is None:
            self._last_feed = t0
        k = 0  # deadline index
        while True:
            if self._stop:
                stats.stopped_by = "stop"
                return stats
            if steps is not None and stats.steps >= steps:
                return stats
            now = self.clock()
            if self.overrun == "skip" and k > 0:
                behind = int((now - t0) / self.period) - k  # deadlines wholly gone while the last step ran
                if behind > 0:
                    stats.missed += behind
                    k += behind
            due = t0 + k * self.period
            if duration is not None and due - t0 >= duration:
                return stats
            if now < due:
                self.sleep(due - now)
                now = self.clock()
            if self.stall_timeout is not None and now - self._last_feed > self.stall_timeout:
                return self._halt(stats, "stall")
            begin = now
            go_on = self.step(stats.steps)
            end = self.clock()
            stats.steps += 1
            if len(stats.latency) < self.keep:
                stats.latency.append(end - begin)
                stats.lateness.append(begin - due)
            if go_on is False:
                stats.stopped_by = "step"
                return stats
            if end > due + self.period:
                stats.overruns += 1
                if end - (due + self.period) > self.watchdog_periods * self.period:
                    return self._halt(stats, "overrun")
            k += 1
