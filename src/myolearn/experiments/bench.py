"""Benchmarks of the learning core (``myolearn bench``).

Every figure is measured over several repeats and reported with its median,
min and max, and, where it has one, the median of a baseline measured in the
same process (interleaved with the repeats), so that the ratio holds when the
machine is noisy. Memory figures run each configuration in a fresh Python
process and read its peak resident set size.

The input stream is smooth, as a recording sampled every 5 ms is: four
sinusoids of different phases through [0.1, 0.9] at 0.7 rad/s.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..features import TileCoder, Tiling
from ..learn import GVF, ActorCritic, Horde, TDLambda
from .baselines import DenseActorCritic

__all__ = ["Figure", "run_benchmarks", "smooth_stream", "pilarski2011_tiles", "pilarski2011_learner"]


@dataclass
class Figure:
    """One measured number and how it compares with its target."""

    name: str
    unit: str
    median: float
    min: float
    max: float
    target: float | None = None
    higher_is_better: bool = True
    baseline: dict[str, Any] | None = None
    ratio: float | None = None
    details: dict[str, Any] = field(default_factory=dict)

    @property
    def passed(self) -> bool | None:
        if self.target is None:
            return None
        return self.median >= self.target if self.higher_is_better else self.median <= self.target

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d["passed"] = self.passed
        return d


# ---------------------------------------------------------------------------- configurations
def smooth_stream(T: int, d: int = 4, dt: float = 0.005) -> np.ndarray:
    """T x d smooth inputs in [0.1, 0.9]: sinusoids at 0.7 rad/s sampled every ``dt`` s."""
    t = np.arange(T) * dt
    return np.stack([0.5 + 0.4 * np.sin(0.7 * t + 1.3 * k) for k in range(d)], axis=1)


def pilarski2011_tiles(memory_size: int | None = None) -> TileCoder:
    """The 2011 paper's coder: 25 tilings at N = 5, 8, 12, 20 over 4 inputs plus a bias unit."""
    return TileCoder([(0.0, 1.0)] * 4, [Tiling((0, 1, 2, 3), n, 25) for n in (5, 8, 12, 20)],
                     memory_size=memory_size)


def pilarski2011_learner(tiles: TileCoder, seed: int = 0, prefault: bool = False) -> ActorCritic:
    """The 2011 actor-critic: critic plus two actors, accumulating traces, lambda 0.3, gamma 0.99."""
    m = tiles.n_active
    return ActorCritic(tiles, 2, alpha_v=0.1 / m, alpha_mu=0.01 / m, gamma=0.99, lambda_v=0.3, lambda_w=0.3,
                       critic_trace="accumulating", sigma_c=1023.0, sigma_min=1.0, action_low=-1023.0,
                       action_high=1023.0, seed=seed, prefault=prefault)


def _goal_reward(O: np.ndarray) -> np.ndarray:
    return np.where(np.abs(O[:, 0] - O[:, 1]) < 0.1, 1.0, -0.5)


def _rate(fn: Callable[[], int]) -> float:
    t0 = time.perf_counter()
    n = fn()
    return n / (time.perf_counter() - t0)


def _dense_2011(tiles: TileCoder, O: np.ndarray) -> DenseActorCritic:
    dense = DenseActorCritic(tiles, 2, alpha_v=0.1 / 101, alpha_w=0.01 / 101, gamma=0.99, lambda_=0.3,
                             sigma_c=1023.0, sigma_min=1.0, low=-1023.0, high=1023.0)
    dense.start(O[0])
    return dense


def _dense_rate(dense: DenseActorCritic, O: np.ndarray, R: np.ndarray, steps: int) -> float:
    """Steps per second of the dense textbook baseline over the next ``steps`` rows."""

    def loop() -> int:
        for i in range(1, steps + 1):
            dense.step(R[i], O[i])
        return steps

    return _rate(loop)


def _summary(xs: list[float]) -> tuple[float, float, float]:
    return float(np.median(xs)), float(np.min(xs)), float(np.max(xs))


# ---------------------------------------------------------------------------- figures
def bench_ac_step(repeats: int, steps: int, baseline_steps: int) -> Figure:
    tiles = pilarski2011_tiles()
    O = smooth_stream(steps + 1)
    R = _goal_reward(O)
    ours, base = [], []
    dense = _dense_2011(tiles, O)
    warm = pilarski2011_learner(tiles)
    warm.start(O[0])
    warm.step(R[1], O[1])  # compile before timing
    for r in range(repeats):
        ac = pilarski2011_learner(tiles, seed=r)
        ac.start(O[0])

        def loop() -> int:
            step = ac.step
            for i in range(1, steps + 1):
                step(R[i], O[i])
            return steps

        ours.append(_rate(loop))

        base.append(_dense_rate(dense, O, R, baseline_steps))
    med, lo, hi = _summary(ours)
    bmed = float(np.median(base))
    return Figure("ac2011_step", "steps/s", med, lo, hi, target=100_000,
                  baseline={"name": "dense numpy Algorithm 1 (same configuration)", "median": bmed},
                  ratio=med / bmed, details={"features": tiles.n_features, "active": tiles.n_active,
                                             "api": "ActorCritic.step(reward, obs)", "steps_per_repeat": steps})


def bench_ac_run(repeats: int, steps: int, baseline_steps: int, prefault: bool = True) -> Figure:
    """Compiled whole-recording replay. ``prefault=True`` is the configuration for offline
    throughput (weights on touched huge pages); ``False`` (the default for learners) adds
    the first-touch page faults of a fresh learner to the figure."""
    tiles = pilarski2011_tiles()
    O = smooth_stream(steps)
    R = _goal_reward(O)
    pilarski2011_learner(tiles).run(O[:10], R[:10])  # compile
    dense = _dense_2011(tiles, O)
    ours, base = [], []
    for r in range(repeats):
        ac = pilarski2011_learner(tiles, seed=r, prefault=prefault)
        ours.append(_rate(lambda: len(ac.run(O, R))))

        base.append(_dense_rate(dense, O, R, baseline_steps))
    med, lo, hi = _summary(ours)
    bmed = float(np.median(base))
    return Figure("ac2011_run" if prefault else "ac2011_run_fresh_lazy", "steps/s", med, lo, hi,
                  target=300_000 if prefault else None,
                  baseline={"name": "dense numpy Algorithm 1 (same configuration)", "median": bmed},
                  ratio=med / bmed, details={"api": "ActorCritic.run(observations, rewards)",
                                             "prefault": prefault, "steps_per_repeat": steps})


def bench_feature_invariance(repeats: int, steps: int, prefault: bool = True) -> Figure:
    """Cost of a compiled step at 10^4 and 10^7 hashed features (same stream, same process).

    With ``prefault`` the figure is the cost of the step itself; without, a
    fresh learner's first touches of its (larger) memory are included too.
    """
    O = smooth_stream(steps)
    R = _goal_reward(O)
    small, large = pilarski2011_tiles(10**4), pilarski2011_tiles(10**7)
    pilarski2011_learner(small).run(O[:10], R[:10])
    t_small, t_large = [], []
    for r in range(repeats):
        for tiles, out in ((small, t_small), (large, t_large)):
            ac = pilarski2011_learner(tiles, seed=r, prefault=prefault)
            out.append(1e6 / _rate(lambda: len(ac.run(O, R))))
    ratios = [b / a for a, b in zip(t_small, t_large, strict=True)]
    med, lo, hi = _summary(ratios)
    return Figure("step_cost_1e7_over_1e4" + ("" if prefault else "_fresh_lazy"), "ratio", med, lo, hi,
                  target=1.2 if prefault else None, higher_is_better=False,
                  details={"us_per_step_1e4": float(np.median(t_small)), "prefault": prefault,
                           "us_per_step_1e7": float(np.median(t_large)), "steps_per_repeat": steps})


def _horde_figure(name: str, tiles: TileCoder, n_gvfs: int, gamma: float, lambda_: float, repeats: int,
                  steps: int, target: float, baseline_learners: int = 10) -> Figure:
    O = smooth_stream(steps + 1)
    X = tiles.indices_batch(O)
    m = tiles.n_active
    C = np.stack([np.sin(0.01 * np.arange(steps + 1) * (1 + i % 7)) for i in range(n_gvfs)], axis=1)
    gvfs = [GVF(f"g{i}", gamma, lambda_, 0.1 / m) for i in range(n_gvfs)]
    warm = Horde(tiles.n_features, gvfs[:1])
    warm.update(X[0], C[0, :1], X[1])
    base_learners = [TDLambda(tiles.n_features, alpha=0.1 / m, gamma=gamma, lambda_=lambda_)
                     for _ in range(baseline_learners)]
    base_learners[0].update(X[0], 0.0, X[1])
    ours, base = [], []
    base_steps = max(200, steps // 20)
    for _ in range(repeats):
        h = Horde(tiles.n_features, gvfs, prefault=True)

        def loop() -> int:
            up = h.update
            for i in range(steps):
                up(X[i], C[i], X[i + 1])
            return steps

        ours.append(_rate(loop))

        def bloop() -> int:
            for i in range(base_steps):
                for j, td in enumerate(base_learners):
                    td.update(X[i], C[i, j], X[i + 1])
            return base_steps

        base.append(_rate(bloop) * baseline_learners / n_gvfs)  # independent learners: linear in their number
    med, lo, hi = _summary(ours)
    bmed = float(np.median(base))
    return Figure(name, "steps/s", med, lo, hi, target=target,
                  baseline={"name": f"{n_gvfs} independent TDLambda learners in a Python loop "
                                    f"(measured with {baseline_learners}, scaled)", "median": bmed},
                  ratio=med / bmed,
                  details={"gvfs": n_gvfs, "features": tiles.n_features, "active": m, "gamma": gamma,
                           "lambda": lambda_, "trace_rows_at_end": len(h.trace), "prefault": True,
                           "api": "Horde.update(x, c, x_next)"})


def bench_horde_100(repeats: int, steps: int) -> Figure:
    return _horde_figure("horde_100gvf_4.6M", pilarski2011_tiles(), 100, 0.99, 0.7, repeats, steps, 40_000)


def bench_horde_1000(repeats: int, steps: int) -> Figure:
    return _horde_figure("horde_1000gvf_100k", pilarski2011_tiles(100_000), 1000, 0.99, 0.7, repeats,
                         steps, 5_000)


def bench_loop(seconds: float, busy: bool) -> Figure:
    """The 2011 learner and the simulated Smart Arm in the fixed-rate loop at 200 Hz, real clock.

    ``busy``: another process spins on the second core meanwhile. The figure
    is the p99 lateness (jitter) of step starts, in ms.
    """
    import multiprocessing as mp

    from ..arms import SmartArm
    from ..runtime import FixedRateLoop

    tiles = pilarski2011_tiles()
    ac = pilarski2011_learner(tiles)
    arm = SmartArm(dt=0.005)
    O = smooth_stream(int(seconds * 200) + 2)
    a = ac.start(O[0])

    def step(k: int) -> None:
        nonlocal a
        u = np.zeros(5)
        u[1], u[3] = a[0], a[1]
        arm.command(u)
        a = ac.step(-0.5, O[k + 1])

    spinner = None
    if busy:
        spinner = mp.get_context("spawn").Process(target=_spin, args=(seconds + 2,), daemon=True)
        spinner.start()
        time.sleep(0.5)
    try:
        stats = FixedRateLoop(200.0, step, watchdog_periods=20).run(duration=seconds)
    finally:
        if spinner is not None:
            spinner.terminate()
    s = stats.summary()
    return Figure("loop200hz_p99_jitter_" + ("busy" if busy else "idle"), "ms", s["lateness_p99_ms"],
                  float(np.min(stats.lateness)) * 1e3, s["lateness_max_ms"], target=None if busy else 1.0,
                  higher_is_better=False,
                  details={"steps": stats.steps, "overruns": stats.overruns, "missed": stats.missed,
                           "late_waits": stats.late_waits, "late_wait_overruns": stats.late_wait_overruns,
                           "watchdog_stop": stats.stopped_by, "latency_p50_ms": s["latency_p50_ms"],
                           "latency_p99_ms": s["latency_p99_ms"], "latency_max_ms": s["latency_max_ms"],
                           "other_core": "busy" if busy else "idle"})


def _recording_run(setup: tuple, folder: Path | None, seconds: float, realtime: bool,
                   pinned: bool, spin: float = 0.0) -> dict[str, Any]:
    """One 200 Hz run of the 2011 learner and the Smart Arm, recording its streams and a camera into
    ``folder`` (None: no recording).

    ``setup``: the learner, arm, input stream and frame, built once for all runs, so that no run frees or
    allocates hundreds of megabytes around the next: work a live session does not do.
    ``pinned``: the loop on the last CPU and the writer on the others (with at least two CPUs).
    ``spin``: the loop's busy wait before each deadline (s; :class:`myolearn.runtime.FixedRateLoop`).
    """
    from ..io.bag import Recorder
    from ..runtime import FixedRateLoop

    ac, arm, O, frame = setup
    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    pin = pinned and len(cpus) >= 2
    rec = None
    if folder is not None:
        rec = Recorder(folder, metadata={"bench": "recording"}, background="process",
                       writer_cpus=cpus[:-1] if pin else None)
        for topic, kind, labels in (("/emg", "array", ["s1", "s2"]), ("/targets", "array", ["elbow", "wrist"]),
                                    ("/arm/joint_states", "joint_state", None),
                                    ("/command", "array", ["e", "w"]), ("/reward", "array", ["r"]),
                                    ("/camera", "image", None)):
            rec.add_stream(topic, kind, labels)
        rec.image("/camera", 0.0, frame)  # warm the writer
        rec.flush()
    a = ac.start(O[0])
    t0 = time.monotonic()
    frames = 0

    def step(k: int) -> None:
        nonlocal a, frames
        u = np.zeros(5)
        u[1], u[3] = a[0], a[1]
        arm.command(u)
        a = ac.step(-0.5, O[k + 1])
        if rec is None:
            return
        t = time.monotonic() - t0
        rec.array("/emg", t, O[k + 1, 2:])
        rec.array("/targets", t, O[k + 1, :2])
        rec.joint_state("/arm/joint_states", t, ["elbow", "wrist_flexion"], arm.servo.position[[1, 3]])
        rec.array("/command", t, a)
        rec.array("/reward", t, [-0.5])
        if (k * 30) // 200 != ((k - 1) * 30) // 200:
            rec.image("/camera", t, frame)
            frames += 1

    steal0 = _steal_seconds()
    w0 = _process_faults_and_cpu(rec.writer_pid) if rec is not None else None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # realtime refused: reported in the details
        stats = FixedRateLoop(200.0, step, watchdog_periods=20, realtime=realtime,
                              cpu=cpus[-1] if pin else None, spin=spin).run(duration=seconds)
    steal = _steal_seconds() - steal0
    sm = stats.summary()
    out = {"overruns": stats.overruns, "steps": stats.steps, "realtime": stats.realtime, "pinned": pin,
           "spin_ms": spin * 1e3, "loop_cpu_fraction": round(stats.cpu_fraction, 3),
           "late_waits": stats.late_waits, "late_wait_overruns": stats.late_wait_overruns,
           "vm_steal_s": round(steal, 3) if steal == steal else None,
           "lateness_p99_ms": sm["lateness_p99_ms"], "lateness_max_ms": sm["lateness_max_ms"],
           "latency_p99_ms": sm["latency_p99_ms"], "latency_max_ms": sm["latency_max_ms"],
           "watchdog_stop": stats.stopped_by}
    if rec is not None:
        rec.flush()
        w1 = _process_faults_and_cpu(rec.writer_pid)
        if w0 is not None and w1 is not None:
            out.update(writer_faults_per_s=round((w1[0] - w0[0]) / stats.wall_time),
                       writer_cpu_fraction=round((w1[1] - w0[1]) / stats.wall_time, 3))
        rec.close()
        size = sum(f.stat().st_size for f in folder.rglob("*.mcap"))
        out.update(frames=frames, messages_written=rec.messages, buffer_waits=rec.waits, MB_per_s=size / 1e6 / seconds)
    return out


def _process_faults_and_cpu(pid: int | None) -> tuple[int, float] | None:
    """A process's minor page faults and CPU seconds so far (Linux /proc), or None."""
    try:
        f = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return int(f[7]), (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError, TypeError):
        return None


def _steal_seconds() -> float:
    """Time this virtual machine's CPUs were runnable but not run by the host (Linux /proc/stat), or NaN."""
    try:
        fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return float("nan")


def bench_recording(seconds: float, repeats: int) -> Figure:
    """The 2011 learner at 200 Hz recording its streams and a 640 x 480 camera at 30 fps: overruns.

    The figure is the median overrun count over ``repeats`` runs of
    ``seconds`` (20 s: 4000 steps) in the configuration recommended for labs
    on a virtual machine (``myolearn live`` with ``"cpu"``, ``"realtime"``
    and ``"spin": 0.0035``): the loop pinned to the last CPU under SCHED_FIFO
    (where permitted), busy-waiting the last 3.5 ms before each deadline
    (its CPU halts for about 1 ms of each 5 ms period instead of 4), the
    recorder's writer process at SCHED_IDLE on the other CPUs. Interleaved
    with them in the same process: the baseline, the same loop without
    recording, whose overruns are the machine's own; the same recording with
    a loop that sleeps to each deadline (``spin=0``); and once, the
    recording with the defaults (no pinning, ordinary policy, no spin). Each
    run reports the CPU time the host stole from this virtual machine
    meanwhile (``vm_steal_s``, Linux /proc/stat; 10 ms resolution), the
    loop thread's share of its CPU (``loop_cpu_fraction``), and how many of
    its overruns followed a wait in which the loop's thread did not run for
    over 1 ms (``late_wait_overruns``, see :class:`myolearn.runtime.LoopStats`),
    and the writer process's minor page faults a second and share of a CPU
    (``writer_faults_per_s``, ``writer_cpu_fraction``; see
    :data:`myolearn.io.bag.WRITER_MALLOC`).

    The target is the issue's: no overrun. Why the spin: a kernel trace on
    this project's virtual machine showed an overrun of a sleeping loop
    whose timer interrupt the host delivered 4.2 ms late; the spin absorbs
    such wake-ups and cuts the jitter tenfold, though overruns from the host
    stopping a running CPU remain (see :mod:`myolearn.runtime.loop`).
    """
    import tempfile

    from ..arms import SmartArm
    from ..io.bag import Playback

    setup = (pilarski2011_learner(pilarski2011_tiles(), prefault=True),  # real time: no page faults in steps
             SmartArm(dt=0.005), smooth_stream(int(seconds * 200) + 2),
             np.random.default_rng(0).integers(0, 255, (480, 640, 3), dtype=np.uint8))
    spin = 0.0035  # of the 5 ms period: the loop's CPU stays under the kernel's 95 % limit for SCHED_FIFO
    labs, bases, sleeping = [], [], []
    recorded: list[tuple[Path, dict[str, Any]]] = []  # read back after all runs

    def recording(folder: Path, **kw: Any) -> dict[str, Any]:
        r = _recording_run(setup, folder, seconds, **kw)
        recorded.append((folder, r))
        return r

    with tempfile.TemporaryDirectory() as d:  # kept to the end: no run frees the last one's files
        for i in range(repeats):
            labs.append(recording(Path(d) / f"run{i}", realtime=True, pinned=True, spin=spin))
            bases.append(_recording_run(setup, None, seconds, realtime=True, pinned=True, spin=spin))
            sleeping.append(recording(Path(d) / f"sleep{i}", realtime=True, pinned=True))
        default = recording(Path(d) / "defaults", realtime=False, pinned=False)
        for folder, r in recorded:  # every message reads back
            r["messages_read_back"] = sum(1 for _ in Playback(folder))
    n = [float(r["overruns"]) for r in labs]
    b = float(np.median([r["overruns"] for r in bases]))
    return Figure("recording_200hz_camera_30fps_overruns", "overruns", float(np.median(n)), min(n), max(n),
                  target=0.0, higher_is_better=False,
                  baseline={"name": "the same loop without recording (overruns)", "median": b},
                  details={"runs": labs, "without_recording": bases, "sleeping_loop": sleeping,
                           "defaults": default,
                           "overruns_per_run": [r["overruns"] for r in labs],
                           "overruns_per_run_without_recording": [r["overruns"] for r in bases],
                           "overruns_per_run_sleeping_loop": [r["overruns"] for r in sleeping],
                           "late_wait_overruns_per_run": [r["late_wait_overruns"] for r in labs],
                           "late_wait_overruns_per_run_sleeping_loop": [r["late_wait_overruns"] for r in sleeping],
                           "vm_steal_s_per_run": [r["vm_steal_s"] for r in labs],
                           "writer_faults_per_s_per_run": [r.get("writer_faults_per_s") for r in labs]})


def _spin(seconds: float) -> None:
    end = time.monotonic() + seconds
    x = 0
    while time.monotonic() < end:
        x += 1


_MEM_SCRIPT = """
import json, resource, sys
import numpy as np
from myolearn.experiments.bench import pilarski2011_tiles, pilarski2011_learner, smooth_stream, _goal_reward
from myolearn.learn import GVF, Horde
kind, steps = sys.argv[1], int(sys.argv[2])
O = smooth_stream(steps)
if kind == "ac2011":
    ac = pilarski2011_learner(pilarski2011_tiles())
    ac.run(O, _goal_reward(O))
    weights = ac.W.nbytes
else:
    tiles = pilarski2011_tiles()
    X = tiles.indices_batch(O)
    h = Horde(tiles.n_features, [GVF(f"g{i}", 0.99, 0.7, 0.1 / 101) for i in range(100)])
    h.learn_batch(X, np.sin(np.arange(steps))[:, None] * np.ones(100))
    weights = h.W.nbytes
# VmHWM, not ru_maxrss: Linux carries ru_maxrss over from the parent across fork and exec
hwm = [l for l in open("/proc/self/status") if l.startswith("VmHWM")][0].split()
print(json.dumps({"peak_rss": int(hwm[1]) * 1024, "weights": weights}))
"""


def bench_memory(kind: str, steps: int) -> Figure:
    out = subprocess.run([sys.executable, "-c", _MEM_SCRIPT, kind, str(steps)], capture_output=True, text=True,
                         check=True)
    r = json.loads(out.stdout.strip().splitlines()[-1])
    limit = 1.2 * r["weights"] + 100e6
    peak = float(r["peak_rss"])
    return Figure(f"memory_{kind}", "bytes", peak, peak, peak, target=limit, higher_is_better=False,
                  details={"weight_bytes": r["weights"], "limit": "1.2 x weight bytes + 100 MB",
                           "peak_over_weights": peak / r["weights"], "steps": steps})


# ---------------------------------------------------------------------------- driver
def run_benchmarks(quick: bool = False, only: list[str] | None = None, progress: bool = True) -> list[Figure]:
    """Run the benchmarks (``quick``: fewer, shorter repeats, for smoke tests) and return the figures."""
    rep = 3 if quick else 7
    s = 20_000 if quick else 100_000
    plan: list[tuple[str, Callable[[], Figure]]] = [
        ("ac2011_step", lambda: bench_ac_step(rep, s // 2, 3 if quick else 10)),
        ("ac2011_run", lambda: bench_ac_run(rep, 2 * s, 3 if quick else 10)),
        ("ac2011_run_fresh_lazy", lambda: bench_ac_run(rep, 2 * s, 3 if quick else 10, prefault=False)),
        ("step_cost_1e7_over_1e4", lambda: bench_feature_invariance(2 * rep, s)),  # a ratio of two noisy times
        ("step_cost_1e7_over_1e4_fresh_lazy", lambda: bench_feature_invariance(rep, s, prefault=False)),
        ("horde_100gvf_4.6M", lambda: bench_horde_100(rep, s // 5)),
        ("horde_1000gvf_100k", lambda: bench_horde_1000(rep, s // 20)),
        ("loop200hz_p99_jitter_idle", lambda: bench_loop(3.0 if quick else 20.0, busy=False)),
        ("loop200hz_p99_jitter_busy", lambda: bench_loop(3.0 if quick else 20.0, busy=True)),
        ("recording_200hz_camera_30fps_overruns", lambda: bench_recording(3.0 if quick else 20.0, 2 if quick else 5)),
        ("memory_ac2011", lambda: bench_memory("ac2011", s)),
        ("memory_horde100", lambda: bench_memory("horde100", s // 5)),
    ]
    if only:
        unknown = set(only) - {n for n, _ in plan}
        if unknown:
            raise ValueError(f"unknown benchmark(s) {sorted(unknown)}; known: {[n for n, _ in plan]}")
        plan = [(n, f) for n, f in plan if n in only]
    figures = []
    try:
        from tqdm import tqdm
        it = tqdm(plan, desc="bench", unit="figure", disable=not progress)
    except ImportError:  # pragma: no cover
        it = plan
    for name, fn in it:
        if progress and hasattr(it, "set_postfix_str"):
            it.set_postfix_str(name)
        figures.append(fn())
    return figures


def report(figures: list[Figure]) -> str:
    """A plain-text table of the figures."""
    rows = [f"{'figure':28s} {'median':>14s} {'min':>14s} {'max':>14s} {'target':>14s}  ok   vs baseline"]
    for f in figures:
        tgt = "" if f.target is None else f"{'>=' if f.higher_is_better else '<='}{f.target:,.4g}"
        ok = {True: "yes", False: "NO", None: "-"}[f.passed]
        ratio = "" if f.ratio is None else f"x{f.ratio:,.0f}"
        rows.append(f"{f.name:28s} {f.median:14,.4g} {f.min:14,.4g} {f.max:14,.4g} {tgt:>14s}  {ok:4s} {ratio}")
    return "\n".join(rows)


def to_json(figures: list[Figure]) -> dict[str, Any]:
    return {
        "myolearn": __version__,
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "machine": _machine(),
        "figures": [f.to_json() for f in figures],
    }


def _machine() -> dict[str, Any]:
    import os
    import platform

    return {"platform": platform.platform(), "cpus": os.cpu_count(), "processor": platform.processor()}
