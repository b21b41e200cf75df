"""The recorder and its writer process at their edges (the mutants ``test_bag.py`` let through).

``make mutate ONLY=recorder`` (docs/mutation.md) lists what these kill. Each
test reads the recording back through :class:`Playback` (rosbags underneath)
or checks a documented bound at its edge.
"""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from myolearn.io.rosbag import Playback, Recorder, RecorderError
from myolearn.io.rosbag.writer import Ring


@pytest.mark.parametrize("priority", [0, 19])
def test_writer_priority_edges_are_accepted(tmp_path, priority):
    with Recorder(tmp_path / "s", writer="process", writer_priority=priority, buffer_bytes=2**20) as rec:
        rec.add_stream("/v", "array")
        rec.array("/v", 0.0, [1.0, 2.0])
    assert [m.data.tolist() for m in Playback(tmp_path / "s")] == [[1.0, 2.0]]


@pytest.mark.parametrize(
    "kwargs,problem",
    [
        (dict(writer_priority=20), "writer_priority"),
        (dict(writer_priority=-1), "writer_priority"),
        (dict(buffer_bytes=2**20 - 1), "buffer_bytes must be at least 1 MiB"),
        (dict(segment_seconds=0.0), "segment_seconds must be > 0"),
        (dict(writer_cpus=[]), "writer_cpus"),
    ],
)
def test_bad_settings_are_refused_before_anything_is_written(tmp_path, kwargs, problem):
    with pytest.raises(ValueError, match=problem):
        Recorder(tmp_path / "s", writer="process", **kwargs)
    assert not (tmp_path / "s" / "session.json").exists()


def test_a_joint_state_with_no_velocities_or_efforts(tmp_path):
    with Recorder(tmp_path / "s", writer="process") as rec:
        rec.add_stream("/js", "joint_state")
        rec.joint_state("/js", 1.0, ["elbow", "hand"], [0.5, -0.25])
    (m,) = list(Playback(tmp_path / "s"))
    assert m.data["position"].tolist() == [0.5, -0.25]
    assert len(m.data["velocity"]) == 0 and len(m.data["effort"]) == 0
    assert np.isclose(m.t, 1.0)


def _state(pid: int) -> str:
    return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]


def _wait_until(cond, what: str, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(0.01)


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the writer's state from /proc")
def test_waits_counts_each_call_that_waited_for_room(tmp_path):
    """The writer stopped (SIGSTOP), the ring full: each call waits its timeout, is counted and refused."""
    ring = Ring(tmp_path / "s", 1.0, 2**20, 0, timeout=0.05)
    try:
        ring.put("declare", 0, 0.0, json.dumps(["/v", "array", None, None]).encode(), None, "/v")
        ring.flush()
        os.kill(ring.pid, signal.SIGSTOP)
        _wait_until(lambda: _state(ring.pid) == "T", "the writer to stop")
        big = np.zeros(75_000)  # 600 kB: one fits in the 1 MiB ring, a second does not
        ring.put("array", 0, 1.0, b"", big, "/v")
        assert ring.waits == 0
        for k in (1, 2):
            with pytest.raises(RecorderError, match="has not freed buffer space for 0.05 s"):
                ring.put("array", 0, 2.0, b"", big, "/v")
            assert ring.waits == k
    finally:
        os.kill(ring.pid, signal.SIGCONT)
    assert ring.close() == 1  # the one handed over; the refused two never were


def test_a_killed_writer_is_named_with_its_exit_status(tmp_path):
    ring = Ring(tmp_path / "s", 1.0, 2**20, 0, timeout=5.0)
    os.kill(ring.pid, signal.SIGKILL)
    _wait_until(lambda: ring._proc.poll() is not None, "the writer to die")
    with pytest.raises(RecorderError, match=r"writer process has ended \(exit code -9\)"):
        ring.check()
    with pytest.raises(RecorderError):
        ring.close()


@pytest.mark.parametrize("writer", ["inline", "process"])
def test_integer_values_are_recorded_as_the_numbers_they_are(tmp_path, writer):
    """Joint states and arrays given as integers (counts, a sample index) read back as the same float64s."""
    with Recorder(tmp_path / "s", writer=writer) as rec:
        rec.add_stream("/js", "joint_state")
        rec.add_stream("/v", "array")
        rec.joint_state("/js", 0.0, ["elbow", "hand"], [1, -2], [3, 4], [5, -6])
        rec.array("/v", 0.0, [7, 8, 9])
    js, v = sorted(Playback(tmp_path / "s"), key=lambda m: m.topic)
    assert [js.data[k].tolist() for k in ("position", "velocity", "effort")] == [[1.0, -2.0], [3.0, 4.0], [5.0, -6.0]]
    assert v.data.tolist() == [7.0, 8.0, 9.0]


def test_the_writer_process_ignores_sigint_and_sigterm(tmp_path):
    """The recorder decides when its writer stops: a SIGINT or SIGTERM sent to the writer itself changes nothing."""
    with Recorder(tmp_path / "s", writer="process") as rec:
        rec.add_stream("/v", "array")
        rec.array("/v", 0.0, [0.0])
        rec.flush()
        for sig in (signal.SIGINT, signal.SIGTERM):
            os.kill(rec.writer_pid, sig)
        rec.array("/v", 1.0, [1.0])
        rec.flush()  # the writer answered: it is alive
        assert _state(rec.writer_pid) not in ("Z", "X")
    assert [m.data.tolist() for m in Playback(tmp_path / "s")] == [[0.0], [1.0]]


@pytest.mark.parametrize("writer", ["inline", "process"])
def test_segments_are_segment_seconds_of_recorded_time(tmp_path, writer):
    """Messages at 0, 0.1, ... 0.9 s with 0.5 s segments: two segments of five messages each."""
    with Recorder(tmp_path / "s", segment_seconds=0.5, writer=writer) as rec:
        rec.add_stream("/v", "array")
        for k in range(10):
            rec.array("/v", 100.0 + k / 10, [k])
    pb = Playback(tmp_path / "s")
    assert [p.name for p in pb.paths] == ["segment_00000", "segment_00001"]
    assert [int(m.data[0]) for m in pb] == list(range(10))


@pytest.mark.parametrize("writer", ["inline", "thread", "process"])
@pytest.mark.parametrize("durable", [True, False])
def test_durable_flushes_every_closed_segment_to_the_disk(tmp_path, writer, durable):
    """``durable`` reaches the writer (in the writer process too): each closed segment is counted as flushed."""
    with Recorder(tmp_path / "s", writer=writer, segment_seconds=1.0, durable=durable) as rec:
        rec.add_stream("/v", "array")
        for k in range(5):
            rec.array("/v", 0.6 * k, [float(k)])  # 0.0 .. 2.4 s: three segments
    segments = Playback(tmp_path / "s").paths
    assert len(segments) == 3
    assert rec.synced == (3 if durable else 0)


def test_durable_fsyncs_each_segments_files_and_folders(tmp_path, monkeypatch):
    """The count stands for real fsyncs: every file of a closed segment, its folder and the session folder
    (after those of ``session.json``, which is written durably in any case)."""
    synced: list[str] = []
    real = os.fsync

    def fsync(fd: int) -> None:
        synced.append(os.readlink(f"/proc/self/fd/{fd}"))
        real(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    with Recorder(tmp_path / "s", writer="inline", segment_seconds=1.0, durable=True) as rec:
        rec.add_stream("/v", "array")
        rec.array("/v", 0.0, [1.0])
        rec.array("/v", 1.5, [2.0])
    folder = (tmp_path / "s").resolve()
    want: list[str] = []
    for seg in Playback(tmp_path / "s").paths:
        want += [str(p) for p in sorted(seg.resolve().iterdir())] + [str(seg.resolve()), str(folder)]
    assert synced[-len(want) :] == want and rec.synced == 2
    assert all(Path(f).name in (".session.json.tmp", "s") for f in synced[: -len(want)])
