"""The fixed-rate loop on a simulated clock: no drift, overrun policy, watchdog."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from myolearn.runtime import FixedRateLoop


class FakeClock:
    """A monotonic clock that only moves when slept on or when a step 'works'."""

    def __init__(self) -> None:
        self.t = 1000.0
        self.starts: list[float] = []

    def __call__(self) -> float:
        return self.t

    def sleep(self, dt: float) -> None:
        assert dt >= 0
        self.t += dt

    def work(self, seconds: float) -> None:
        self.t += seconds


def make(rate, costs, **kw):
    clock = FakeClock()

    def step(k):
        clock.starts.append(clock.t)
        clock.work(costs(k))

    return FixedRateLoop(rate, step, clock=clock, sleep=clock.sleep, **kw), clock


def test_no_drift_over_a_long_run():
    loop, clock = make(200.0, lambda k: 0.0031)
    stats = loop.run(steps=100_000)
    starts = np.array(clock.starts) - 1000.0
    assert np.allclose(starts, np.arange(100_000) / 200.0, atol=1e-9)  # absolute deadlines: no drift
    assert stats.overruns == 0 and stats.missed == 0
    s = stats.summary()
    assert s["latency_p50_ms"] == pytest.approx(3.1) and s["lateness_max_ms"] < 1e-6


@given(st.lists(st.floats(0.0, 0.035), min_size=1, max_size=200), st.sampled_from(["skip", "catch_up"]))
def test_overrun_policies(costs, policy):
    period = 0.01
    loop, clock = make(100.0, lambda k: costs[k], overrun=policy, watchdog_periods=100)
    stats = loop.run(steps=len(costs))
    starts = np.array(clock.starts) - 1000.0
    ends = starts + np.array(costs)
    lateness = np.array(stats.lateness)
    eps = 1e-9
    assert stats.steps == len(costs)
    assert (starts[1:] >= ends[:-1] - eps).all()  # one step at a time
    assert (lateness >= -eps).all()  # never before its deadline
    dues = starts - lateness
    if policy == "catch_up":
        assert np.allclose(dues, np.arange(len(costs)) * period) and stats.missed == 0
    else:  # skip: never a whole period late, deadlines on the grid, the skipped ones counted
        assert (lateness < period + eps).all()
        k = np.round(dues / period)
        assert np.allclose(dues, k * period) and k[-1] == len(costs) - 1 + stats.missed
    assert stats.overruns == int(np.sum(ends > dues + period + eps))


def test_skip_counts_missed_periods():
    loop, clock = make(100.0, lambda k: 0.025 if k == 3 else 0.001, watchdog_periods=10)
    stats = loop.run(steps=10)
    starts = np.round((np.array(clock.starts) - 1000.0) * 1000, 6)
    # step 3 runs 30-55 ms: deadlines 40 and 50 pass; the next step starts at once (55 ms), 40 is missed
    assert starts.tolist()[:6] == [0, 10, 20, 30, 55, 60]
    assert stats.overruns == 1 and stats.missed == 1


def test_watchdog_stops_on_long_overrun():
    reasons = []
    loop, clock = make(100.0, lambda k: 0.05 if k == 5 else 0.001, watchdog_periods=3, on_stop=reasons.append)
    stats = loop.run(steps=100)
    assert stats.stopped_by == "overrun" and reasons == ["overrun"] and stats.steps == 6


def test_watchdog_stops_on_stalled_input():
    reasons = []
    clock = FakeClock()
    loop = FixedRateLoop(100.0, lambda k: loop.feed() if k < 20 else None, clock=clock, sleep=clock.sleep,
                         stall_timeout=0.1, on_stop=reasons.append)
    stats = loop.run(steps=1000)
    assert reasons == ["stall"]
    assert 29 <= stats.steps <= 31  # fed until step 19 (0.19 s); 0.1 s later it stops


def test_stop_and_validation():
    clock = FakeClock()
    loop = FixedRateLoop(50.0, lambda k: k < 4, clock=clock, sleep=clock.sleep)
    assert loop.run(steps=100).stopped_by == "step"
    with pytest.raises(ValueError, match="rate"):
        FixedRateLoop(0.0, lambda k: None)
    with pytest.raises(ValueError, match="overrun"):
        FixedRateLoop(10.0, lambda k: None, overrun="burst")
    with pytest.raises(ValueError, match="rt_priority"):
        FixedRateLoop(10.0, lambda k: None, realtime=True, rt_priority=0)


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="no CPU affinity on this platform")
def test_cpu_pins_the_loop_thread_for_the_run():
    cpus = os.sched_getaffinity(0)
    cpu = max(cpus)
    seen = []
    FixedRateLoop(500.0, lambda k: seen.append(os.sched_getaffinity(0)), cpu=cpu).run(steps=3)
    assert seen == [{cpu}] * 3 and os.sched_getaffinity(0) == cpus
    with pytest.raises(ValueError, match="cpu must be one of the CPUs"):
        FixedRateLoop(10.0, lambda k: None, cpu=max(cpus) + 1000)


def _fifo_permitted() -> bool:
    import resource

    return os.geteuid() == 0 or resource.getrlimit(resource.RLIMIT_RTPRIO)[0] >= 50


@pytest.mark.skipif(not hasattr(os, "SCHED_FIFO"), reason="no SCHED_FIFO on this platform")
def test_realtime_runs_under_sched_fifo_and_restores_the_policy():
    """The real kernel: SCHED_FIFO inside the run where permitted, the old policy after; else a warning."""
    seen = []
    before = os.sched_getscheduler(0)
    loop = FixedRateLoop(200.0, lambda k: seen.append(os.sched_getscheduler(0)), realtime=True, rt_priority=10)
    if _fifo_permitted():
        stats = loop.run(steps=5)
        assert stats.realtime and set(seen) == {os.SCHED_FIFO} and stats.summary()["realtime"] is True
    else:
        with pytest.warns(RuntimeWarning, match="SCHED_FIFO was refused"):
            stats = loop.run(steps=5)
        assert not stats.realtime and set(seen) == {before}
    assert os.sched_getscheduler(0) == before


@pytest.mark.skipif(not hasattr(os, "SCHED_FIFO") or os.geteuid() != 0, reason="needs root to drop privileges")
def test_realtime_refused_for_an_unprivileged_user_warns_and_runs():
    """Run as an unprivileged user with no rtprio limit: the kernel refuses SCHED_FIFO; the loop still runs."""
    code = textwrap.dedent("""
        import os, resource, warnings
        from myolearn.runtime import FixedRateLoop  # imported first: the user cannot read root's files
        resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))
        os.setgid(65534); os.setuid(65534)
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            stats = FixedRateLoop(200.0, lambda k: None, realtime=True).run(steps=5)
        print(stats.steps, stats.realtime, [str(x.message)[:40] for x in w])
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd="/")
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("5 False") and "SCHED_FIFO was refused" in out.stdout


class TickingClock(FakeClock):
    """A fake clock whose every read takes 1 us, so that a busy wait on it ends."""

    def __init__(self) -> None:
        super().__init__()
        self.sleeps: list[float] = []

    def __call__(self) -> float:
        self.t += 1e-6
        return self.t

    def sleep(self, dt: float) -> None:
        self.sleeps.append(dt)
        super().sleep(dt)


@pytest.mark.parametrize("spin", [0.0, 0.002, 0.01, float("inf")])
def test_spin_sleeps_to_spin_seconds_before_the_deadline_then_busy_waits(spin):
    clock = TickingClock()
    starts = []

    def step(k):
        starts.append(clock.t)
        clock.work(0.003)

    stats = FixedRateLoop(100.0, step, clock=clock, sleep=clock.sleep, spin=spin).run(steps=50)
    dues = 1000.0 + np.arange(50) * 0.01 + 1e-6  # the first read, at 1000 + 1 us, is t0
    late = np.array(starts) - dues
    sleeps = np.array(clock.sleeps)
    if spin >= 0.01 - 0.003:  # never asleep: a period minus the step is shorter than the spin
        assert sleeps.size == 0
    else:  # each wait sleeps to `spin` before the deadline (less the few reads since the step ended)
        assert sleeps.size == 49 and np.allclose(sleeps, 0.01 - 0.003 - spin, atol=5e-6)
    if spin > 0:  # and the spin ends on the deadline, within a read or two
        assert (late >= 0).all() and (late[1:] < 3e-6).all()
    assert stats.overruns == 0 and stats.steps == 50


def test_spin_validation():
    with pytest.raises(ValueError, match="spin must be >= 0"):
        FixedRateLoop(100.0, lambda k: None, spin=-0.001)
    with pytest.raises(ValueError, match="spin must be >= 0"):
        FixedRateLoop(100.0, lambda k: None, spin=float("nan"))
    with pytest.raises(ValueError, match="SCHED_FIFO thread that never sleeps"):
        FixedRateLoop(100.0, lambda k: None, realtime=True, spin=0.01)
    FixedRateLoop(100.0, lambda k: None, realtime=True, spin=0.005)  # part of the period: allowed


def test_a_spinning_loop_uses_its_core_and_a_sleeping_one_does_not():
    """The real clock and the kernel's count of this thread's CPU time (LoopStats.cpu_fraction)."""
    asleep = FixedRateLoop(200.0, lambda k: None).run(steps=60)
    spinning = FixedRateLoop(200.0, lambda k: None, spin=float("inf")).run(steps=60)
    assert asleep.cpu_fraction < 0.3 < spinning.cpu_fraction  # about 0.01 and 1.0 here
    assert spinning.summary()["cpu_fraction"] == round(spinning.cpu_fraction, 3)
    assert 0.29 < spinning.wall_time < 0.5 + 0.005 * spinning.missed  # 59 periods (and any skipped in a stall)


class LateClock(FakeClock):
    """A fake clock whose sleeps overshoot as told (``late[k]``: seconds for the k-th sleep)."""

    def __init__(self, late: dict[int, float]) -> None:
        super().__init__()
        self.late, self.n = late, 0

    def sleep(self, dt: float) -> None:
        super().sleep(dt + self.late.get(self.n, 0.0))
        self.n += 1


def test_late_waits_and_the_overruns_they_cause_are_counted():
    # 100 Hz, steps of 2 ms; sleep n comes before step n + 1. Sleep 3 wakes 0.5 ms late (not counted); sleep 5
    # wakes 2 ms late (late: step 6 ends 4 ms into its period, no overrun); sleep 7 wakes 9 ms late (late:
    # step 8 ends 11 ms into its period, an overrun); step 11 runs 12 ms (an overrun of its own, not late).
    clock = LateClock({3: 0.0005, 5: 0.002, 7: 0.009})

    def step(k):
        clock.work(0.012 if k == 11 else 0.002)

    stats = FixedRateLoop(100.0, step, clock=clock, sleep=clock.sleep, watchdog_periods=10).run(steps=15)
    assert stats.late_waits == 2 and stats.overruns == 2 and stats.late_wait_overruns == 1
    s = stats.summary()
    assert s["late_waits"] == 2 and s["late_wait_overruns"] == 1


def test_a_clock_jump_in_the_spin_is_a_late_wait():
    class JumpingClock(TickingClock):
        def __call__(self) -> float:
            self.reads = getattr(self, "reads", 0) + 1
            if self.reads == 500:  # in the spin before step 1 (a period is 10,000 reads of 1 us)
                self.t += 0.002
            return super().__call__()

    clock = JumpingClock()
    stats = FixedRateLoop(100.0, lambda k: None, clock=clock, sleep=clock.sleep, spin=float("inf")).run(steps=4)
    assert stats.late_waits == 1 and stats.overruns == 0


@pytest.mark.parametrize("spin", [0.0, float("inf")])
def test_a_stopped_process_is_seen_as_a_late_wait(spin):
    """The real kernel: the test process is stopped (SIGSTOP) for 60 ms while its loop waits."""
    proc = subprocess.Popen(["sh", "-c", f"sleep 0.3; kill -STOP {os.getpid()}; sleep 0.06; kill -CONT {os.getpid()}"])
    try:
        stats = FixedRateLoop(50.0, lambda k: None, spin=spin, watchdog_periods=20).run(steps=40)
    finally:
        proc.wait(timeout=10)
    # the trivial step takes a few us of each 20 ms: the stop falls in a wait (the odds otherwise ~1e-4)
    assert stats.late_waits >= 1 and stats.overruns >= 1 and stats.late_wait_overruns == stats.overruns
