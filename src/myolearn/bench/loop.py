"""Benchmarks of the fixed-rate loop and of recording in it (``myolearn bench``).

* ``loop200hz_p99_jitter_idle`` / ``_busy``: the 2011 learner and the
  simulated Smart Arm in :class:`~myolearn.runtime.FixedRateLoop` at 200 Hz
  on the real clock, the other core idle or busy: the p99 start lateness.
* ``recording_200hz_camera_30fps_overruns``: the same loop recording its
  streams and a 640 x 480 camera at 30 fps through the recorder's writer
  process: overruns, against the same loop without recording, interleaved.
"""

from __future__ import annotations

import os
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from .core import Figure, pilarski2011_learner, pilarski2011_tiles, smooth_stream

__all__ = ["bench_loop", "bench_recording"]

JOINTS = (1, 3)  # the Smart Arm's elbow and wrist flexion: the 2011 learner's two actions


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
        arm.command_joints(JOINTS, a)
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
    return Figure(
        "loop200hz_p99_jitter_" + ("busy" if busy else "idle"),
        "ms",
        s["lateness_p99_ms"],
        float(np.min(stats.lateness)) * 1e3,
        s["lateness_max_ms"],
        target=None if busy else 1.0,
        higher_is_better=False,
        details={
            "steps": stats.steps,
            "overruns": stats.overruns,
            "missed": stats.missed,
            "late_waits": stats.late_waits,
            "late_wait_overruns": stats.late_wait_overruns,
            "watchdog_stop": stats.stopped_by,
            "latency_p50_ms": s["latency_p50_ms"],
            "latency_p99_ms": s["latency_p99_ms"],
            "latency_max_ms": s["latency_max_ms"],
            "other_core": "busy" if busy else "idle",
        },
    )


def _recording_run(
    setup: tuple, folder: Path | None, seconds: float, realtime: bool, pinned: bool, spin: float = 0.0
) -> dict[str, Any]:
    """One 200 Hz run of the 2011 learner and the Smart Arm, recording its streams and a camera into
    ``folder`` (None: no recording).

    ``setup``: the learner, arm, input stream and frame, built once for all runs, so that no run frees or
    allocates hundreds of megabytes around the next: work a live session does not do.
    ``pinned``: the loop on the last CPU and the writer on the others (with at least two CPUs).
    ``spin``: the loop's busy wait before each deadline (s; :class:`myolearn.runtime.FixedRateLoop`).
    """
    from ..io.rosbag import Recorder
    from ..runtime import FixedRateLoop

    ac, arm, O, frame = setup
    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    pin = pinned and len(cpus) >= 2
    rec = None
    if folder is not None:
        rec = Recorder(
            folder, metadata={"bench": "recording"}, writer="process", writer_cpus=cpus[:-1] if pin else None
        )
        for topic, kind, labels in (
            ("/emg", "array", ["s1", "s2"]),
            ("/targets", "array", ["elbow", "wrist"]),
            ("/arm/joint_states", "joint_state", None),
            ("/command", "array", ["e", "w"]),
            ("/reward", "array", ["r"]),
            ("/camera", "image", None),
        ):
            rec.add_stream(topic, kind, labels)
        rec.image("/camera", 0.0, frame)  # warm the writer
        rec.flush()
    a = ac.start(O[0])
    t0 = time.monotonic()
    frames = 0

    def step(k: int) -> None:
        nonlocal a, frames
        arm.command_joints(JOINTS, a)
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
        stats = FixedRateLoop(
            200.0, step, watchdog_periods=20, realtime=realtime, cpu=cpus[-1] if pin else None, spin=spin
        ).run(duration=seconds)
    steal = _steal_seconds() - steal0
    sm = stats.summary()
    out = {
        "overruns": stats.overruns,
        "steps": stats.steps,
        "realtime": stats.realtime,
        "pinned": pin,
        "spin_ms": spin * 1e3,
        "loop_cpu_fraction": round(stats.cpu_fraction, 3),
        "late_waits": stats.late_waits,
        "late_wait_overruns": stats.late_wait_overruns,
        "vm_steal_s": round(steal, 3) if steal == steal else None,
        "lateness_p99_ms": sm["lateness_p99_ms"],
        "lateness_max_ms": sm["lateness_max_ms"],
        "latency_p99_ms": sm["latency_p99_ms"],
        "latency_max_ms": sm["latency_max_ms"],
        "watchdog_stop": stats.stopped_by,
    }
    if rec is not None:
        rec.flush()
        w1 = _process_faults_and_cpu(rec.writer_pid)
        if w0 is not None and w1 is not None:
            out.update(
                writer_faults_per_s=round((w1[0] - w0[0]) / stats.wall_time),
                writer_cpu_fraction=round((w1[1] - w0[1]) / stats.wall_time, 3),
            )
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
    :data:`myolearn.io.rosbag.WRITER_MALLOC`).

    The target is the issue's: no overrun. Why the spin: a kernel trace on
    this project's virtual machine showed an overrun of a sleeping loop
    whose timer interrupt the host delivered 4.2 ms late; the spin absorbs
    such wake-ups and cuts the jitter tenfold, though overruns from the host
    stopping a running CPU remain (see :mod:`myolearn.runtime.loop`).
    """

    from ..arms import SmartArm
    from ..io.rosbag import Playback

    setup = (
        pilarski2011_learner(pilarski2011_tiles(), prefault=True),  # real time: no page faults in steps
        SmartArm(dt=0.005),
        smooth_stream(int(seconds * 200) + 2),
        np.random.default_rng(0).integers(0, 255, (480, 640, 3), dtype=np.uint8),
    )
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
    return Figure(
        "recording_200hz_camera_30fps_overruns",
        "overruns",
        float(np.median(n)),
        min(n),
        max(n),
        target=0.0,
        higher_is_better=False,
        baseline={"name": "the same loop without recording (overruns)", "median": b},
        details={
            "runs": labs,
            "without_recording": bases,
            "sleeping_loop": sleeping,
            "defaults": default,
            "overruns_per_run": [r["overruns"] for r in labs],
            "overruns_per_run_without_recording": [r["overruns"] for r in bases],
            "overruns_per_run_sleeping_loop": [r["overruns"] for r in sleeping],
            "late_wait_overruns_per_run": [r["late_wait_overruns"] for r in labs],
            "late_wait_overruns_per_run_sleeping_loop": [r["late_wait_overruns"] for r in sleeping],
            "vm_steal_s_per_run": [r["vm_steal_s"] for r in labs],
            "writer_faults_per_s_per_run": [r.get("writer_faults_per_s") for r in labs],
        },
    )


def _spin(seconds: float) -> None:
    end = time.monotonic() + seconds
    x = 0
    while time.monotonic() < end:
        x += 1
