"""The recorder and its writer process at their edges (the mutants ``test_bag.py`` let through).

``make mutate ONLY=recorder`` (docs/mutation.md) lists what these kill. Each
test reads the recording back through :class:`Playback` (rosbags underneath)
or checks a documented bound at its edge.
"""

from __future__ import annotations

import errno
import io
import json
import os
import signal
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from myolearn.io.rosbag import Playback, Recorder, RecorderError
from myolearn.io.rosbag.writer import Ring
from myolearn.processes.ring import CONTROL
from test_bag import _reapable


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
        (dict(buffer_bytes=2**20 - 1), "buffer_bytes must be a multiple of 8 from 1 MiB"),
        (dict(buffer_bytes=2**20 + 4), "buffer_bytes must be a multiple of 8 from 1 MiB"),  # the ring's words
        (dict(buffer_bytes=2**32), "buffer_bytes must be a multiple of 8 from 1 MiB to under 4 GiB"),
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
    with pytest.raises(RecorderError, match=r"writer process has ended \(exit code -9\)"):  # at once, not timed out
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
        if writer == "process":
            assert rec.synced == 0  # the writer process reports its count when it finishes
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


# ---------------------------------------------------------------------------- the ring's accounting at its edges
_HEADER = 24  # a record's headers (the ring's 8 bytes, writer._REC), then its metadata padded to 8, then the payload


def _declare(ring: Ring, topic: str, kind: str) -> int:
    """Declare a stream on a bare ring and let the writer take it; the bytes the declaration took."""
    meta = json.dumps([topic, kind, None, None]).encode()
    ring.put("declare", 0, 0.0, meta, None, topic)
    ring.flush()
    return _HEADER + (len(meta) + 7) // 8 * 8


def test_a_record_of_exactly_the_buffers_size_fits(tmp_path):
    """An array or an event whose record is exactly the ring's capacity is taken; one 8 bytes more is refused."""
    cap = 2**20
    ring = Ring(tmp_path / "s", 100.0, cap, 0, timeout=30.0)
    _declare(ring, "/v", "array")
    ring.put("declare", 0, 0.0, json.dumps(["/e", "event", None, None]).encode(), None, "/e")
    ring.put("array", 0, 1.0, b"", np.arange((cap - _HEADER) // 8, dtype=np.float64), "/v")
    ring.put("event", 1, 2.0, b"e" * (cap - _HEADER), None, "/e")  # no payload: the text is the whole record
    with pytest.raises(ValueError, match=rf"a '/v' message of {cap + 8} bytes is larger than the recorder's buffer"):
        ring.put("array", 0, 3.0, b"", np.zeros((cap - _HEADER) // 8 + 1), "/v")
    assert ring.close() == 2 and ring.waits == 2  # each waited for the ring to be empty
    assert ring.synced == 0  # a bare ring is not durable unless asked
    v, e = sorted(Playback(tmp_path / "s" / "segment_00000"), key=lambda m: m.topic)[::-1]
    assert len(v.data) == (cap - _HEADER) // 8 and v.data[-1] == (cap - _HEADER) // 8 - 1
    assert e.data == "e" * (cap - _HEADER)


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the writer's state from /proc")
def test_records_up_to_the_rings_end_and_into_its_freed_start_need_no_wait(tmp_path):
    """The writer stopped: a record ending exactly at the ring's end, then one filling exactly the consumed room
    at its start, are both taken without a wait; a third waits, times out and names its stream. Later, with
    every byte consumed (more than the ring's size in all), a small record needs no wait either."""
    cap = 2**20
    ring = Ring(tmp_path / "s", 100.0, cap, 0, timeout=0.2)
    try:
        h0 = _declare(ring, "/v", "array")  # the ring holds [0, h0), consumed
        os.kill(ring.pid, signal.SIGSTOP)
        _wait_until(lambda: _state(ring.pid) == "T", "the writer to stop")
        ring.put("array", 0, 1.0, b"", np.full((cap - h0 - _HEADER) // 8, 1.0), "/v")  # [h0, cap)
        ring.put("array", 0, 2.0, b"", np.full((h0 - _HEADER) // 8, 2.0), "/v")  # [0, h0) again
        assert ring.waits == 0
        with pytest.raises(RecorderError, match=r"has not freed buffer space for 0.2 s \(writing '/v'\)"):
            ring.put("array", 0, 3.0, b"", np.zeros(1), "/v")
        assert ring.waits == 1
    finally:
        os.kill(ring.pid, signal.SIGCONT)
    ring.flush()
    ring.put("array", 0, 4.0, b"", np.full(2, 4.0), "/v")
    assert ring.waits == 1  # the timed-out call only
    assert ring.close() == 3
    got = [m.data for m in Playback(tmp_path / "s" / "segment_00000")]
    assert [len(d) for d in got] == [(cap - h0 - _HEADER) // 8, (h0 - _HEADER) // 8, 2]
    assert [set(d.tolist()) for d in got] == [{1.0}, {2.0}, {4.0}]


def test_a_record_larger_than_the_rest_of_the_ring_goes_to_its_start_once_the_ring_is_empty(tmp_path):
    """0.3 MiB recorded and consumed, then 0.8 MiB of a 1 MiB ring: it does not fit before the end, so it starts at
    0, where nothing is left to consume. (It used to wait for 0.8 MiB of consumption that could never come, as
    if the ring held records it did not, and fail after its timeout as "the disk is too slow".)"""
    cap = 2**20
    ring = Ring(tmp_path / "s", 100.0, cap, 0, timeout=0.5)
    _declare(ring, "/v", "array")
    ring.put("array", 0, 1.0, b"", np.full(int(0.3 * cap) // 8, 1.0), "/v")
    ring.flush()
    ring.put("array", 0, 2.0, b"", np.full(int(0.8 * cap) // 8, 2.0), "/v")
    ring.put("array", 0, 3.0, b"", np.full(int(0.8 * cap) // 8, 3.0), "/v")  # waits for the one before
    assert ring.close() == 3 and ring.waits == 1
    got = [m.data for m in Playback(tmp_path / "s" / "segment_00000")]
    assert [set(d.tolist()) for d in got] == [{1.0}, {2.0}, {3.0}] and len(got[2]) == int(0.8 * cap) // 8


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the writer's state from /proc")
def test_a_record_that_needs_the_whole_ring_empty_goes_in_once_its_last_record_is_consumed(tmp_path):
    """The writer stopped: A (0.6 MiB) handed over, then B (0.7 MiB), which does not fit before the ring's end
    and is longer than everything before it: it needs the ring empty, that is every record up to the head
    consumed. It waits (counted) until the writer, let go, has consumed A, and then goes in at once. (Waiting
    for the writer to consume *past* the head, a ``>=`` in ``Ring._space``'s loop, would wait for a report that
    never comes and fail after the timeout as "the disk is too slow".)"""
    import threading

    cap = 2**20
    ring = Ring(tmp_path / "s", 100.0, cap, 0, timeout=5.0)
    errors: list[BaseException] = []

    def put_b():
        try:
            ring.put("array", 0, 2.0, b"", np.full(int(0.7 * cap) // 8, 2.0), "/v")
        except BaseException as e:  # noqa: BLE001 - reported by the test's thread
            errors.append(e)

    try:
        _declare(ring, "/v", "array")
        os.kill(ring.pid, signal.SIGSTOP)
        _wait_until(lambda: _state(ring.pid) == "T", "the writer to stop")
        ring.put("array", 0, 1.0, b"", np.full(int(0.6 * cap) // 8, 1.0), "/v")
        th = threading.Thread(target=put_b, daemon=True)
        th.start()
        _wait_until(lambda: ring.waits == 1, "B to wait for room")
    finally:
        os.kill(ring.pid, signal.SIGCONT)
    th.join(30.0)
    assert not th.is_alive() and not errors, errors
    assert ring.close() == 2 and ring.waits == 1  # the two arrays (a declaration is not a message)
    got = [m.data for m in Playback(tmp_path / "s" / "segment_00000")]
    assert [set(d.tolist()) for d in got] == [{1.0}, {2.0}]


def _writer_pipes(pid: int) -> tuple[int, int]:
    """The writer's ends of its two pipes (its note pipe's read end, its report pipe's write end), opened here
    through /proc: this process then holds them as a process the writer forked might."""
    spec = json.loads(Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")[3])
    return os.open(f"/proc/{pid}/fd/{spec['rx']}", os.O_RDONLY), os.open(f"/proc/{pid}/fd/{spec['back']}", os.O_WRONLY)


@pytest.mark.skipif(not Path("/proc/self/fd").exists(), reason="opens the writer's pipes through /proc")
def test_a_dead_writer_is_found_every_poll_every_calls_by_its_exit_alone(tmp_path):
    """Each message call counts; every Ring._POLL_EVERY-th checks the writer. Here its pipes outlive it (held
    open, so no write breaks and its report pipe never closes): the check finds the exit, at the call due."""
    every = Ring._POLL_EVERY
    rec = Recorder(tmp_path / "s", writer="process")
    rec.add_stream("/v", "array")  # call 1
    for k in range(2, every + 1):  # calls 2 .. every: the last checks, the writer alive
        rec.array("/v", float(k), [k])
    held = _writer_pipes(rec.writer_pid)
    try:
        os.kill(rec.writer_pid, signal.SIGKILL)
        _wait_until(lambda: _reapable(rec.writer_pid), "the killed writer to end")
        for k in range(every + 1, 2 * every):  # not due: handed over (to nobody)
            rec.array("/v", float(k), [k])
        with pytest.raises(RecorderError, match=r"writer process has ended \(exit code -9\)"):
            rec.array("/v", float(2 * every), [2 * every])  # due
    finally:
        for fd in held:
            os.close(fd)
    with pytest.raises(RecorderError, match="writer process has ended"):
        rec.close()


# ---------------------------------------------------------------------------- the recorder's messages at their edges
def _png(frame: np.ndarray) -> bytes:
    from PIL import Image

    out = io.BytesIO()
    Image.fromarray(frame, mode="RGB").save(out, format="PNG")
    return out.getvalue()


@pytest.mark.parametrize("writer", ["inline", "process"])
def test_refusals_name_the_stream_and_what_was_wrong(tmp_path, writer):
    with Recorder(tmp_path / "s", writer=writer) as rec:
        rec.add_stream("/cam", "image")
        rec.add_stream("/v", "array")
        rec.add_stream("/png", "compressed_image")
        frame = np.zeros((4, 6, 3), dtype=np.uint8)
        cases = [
            (
                lambda: rec.compressed_image("/cam", 0.0, _png(frame), "png"),
                "stream '/cam' was declared as 'image' without a compression, not 'compressed_image'",
            ),
            (lambda: rec.image("/v", 0.0, frame), "stream '/v' was declared as 'array', not 'image'"),
            (lambda: rec.array("/v", float("nan"), [1.0]), "time of a '/v' message is not finite"),
            (lambda: rec.compressed_image("/png", 0.0, 123, "png"), "data of a '/png' frame must be bytes, got int"),
            (
                lambda: rec.compressed_image("/png", 0.0, b"\x89PNG\r\n\x1a\nrest", "jpeg"),
                r"data of a '/png' frame is not JPEG \(it starts with b'\\x89PNG\\r\\n\\x1a\\n', a PNG\)",
            ),
            (
                lambda: rec.compressed_image("/png", 0.0, b"GIF89a-and-more", "png"),
                r"data of a '/png' frame is not PNG \(it starts with b'GIF89a-a'\)$",
            ),
            (lambda: rec.image("/cam", 0.0, np.zeros((4, 6, 4), dtype=np.uint8)), r"got uint8 \(4, 6, 4\)"),
            (lambda: rec.image("/cam", 0.0, np.zeros((4, 6), dtype=np.uint8)), r"got uint8 \(4, 6\)"),
            (lambda: rec.image("/cam", 0.0, np.zeros((4, 6, 3))), r"got float64 \(4, 6, 3\)"),
        ]
        for call, message in cases:
            with pytest.raises(ValueError, match=message):
                call()
        rec.image("/cam", 1.0, frame)  # refusals leave the recorder working
    assert [m.topic for m in Playback(tmp_path / "s")] == ["/cam"]


def test_the_thread_writer_records_the_callers_bytes_as_they_were_at_the_call(tmp_path, monkeypatch):
    """The thread writer writes later, so it keeps its own copy: the caller may reuse its buffer at once (here
    before the writer thread writes anything: each write waits for the test's go-ahead)."""
    import threading

    from myolearn.io.rosbag.segments import SegmentWriter

    go = threading.Event()
    write = SegmentWriter.write

    def held(self, *args):
        assert go.wait(30.0), "the test never let the writer go on"
        write(self, *args)

    monkeypatch.setattr(SegmentWriter, "write", held)
    frame = (np.arange(4 * 6 * 3) % 251).astype(np.uint8).reshape(4, 6, 3)
    encoded = bytearray(_png(frame))
    with Recorder(tmp_path / "s", writer="thread") as rec:
        rec.add_stream("/png", "compressed_image")
        rec.compressed_image("/png", 0.0, encoded, "png")
        encoded[:] = bytes(len(encoded))  # reused: zeros now
        go.set()
    (m,) = list(Playback(tmp_path / "s"))
    assert np.array_equal(m.data, frame)


def test_messages_counts_what_was_handed_over(tmp_path):
    with Recorder(tmp_path / "s", writer="process") as rec:
        rec.add_stream("/v", "array")
        rec.add_stream("/e", "event")
        assert rec.messages == 0  # declarations are not messages
        for k in range(5):
            rec.array("/v", float(k), [k])
        rec.event("/e", 5.0, "cue")
        with pytest.raises(ValueError):
            rec.array("/v", float("inf"), [0])  # refused: not counted
        assert rec.messages == 6
    assert len(list(Playback(tmp_path / "s"))) == 6


@pytest.mark.skipif(not Path("/dev/shm").is_dir(), reason="the ring lives in /dev/shm where there is one")
def test_the_writers_ring_is_shared_memory_all_resident_from_the_start(tmp_path):
    """The ring is a file of /dev/shm (memory, not a disk), unlinked once both ends have it mapped, and the
    writer's mapping is populated at once (no page faults while it writes)."""
    cap = 4 * 2**20
    ring = Ring(tmp_path / "s", 1.0, cap, 0, timeout=5.0)
    try:
        maps, entry = [], None
        for line in Path(f"/proc/{ring.pid}/smaps").read_text().splitlines():
            fields = line.split()
            if "-" in fields[0] and not fields[0].endswith(":"):
                entry = {"path": " ".join(fields[5:])}
                maps.append(entry)
            elif fields[0] == "Rss:":
                entry["rss"] = int(fields[1]) * 1024
        (shm,) = [m for m in maps if "myolearn-recorder-" in m["path"]]
        assert shm["path"].startswith("/dev/shm/myolearn-recorder-") and shm["path"].endswith("(deleted)")
        assert shm["rss"] == cap + CONTROL  # the ring's records and its control page (its positions)
    finally:
        ring.close()


def test_the_rings_file_is_the_users_alone(tmp_path, monkeypatch):
    """The shared-memory file holds everything recorded: it is created readable and writable by its owner only
    (mode 0600, whatever the umask), and afresh (an existing file of that name is an error, not reused)."""
    made: list[tuple[int, int]] = []
    real = os.open

    def open_(path, flags, *args, **kwargs):
        fd = real(path, flags, *args, **kwargs)
        if "myolearn-recorder-" in str(path):
            made.append((flags, os.fstat(fd).st_mode & 0o777))
        return fd

    monkeypatch.setattr(os, "open", open_)
    old = os.umask(0)
    try:
        ring = Ring(tmp_path / "s", 1.0, 2**20, 0, timeout=5.0)
    finally:
        os.umask(old)
    ring.close()
    ((flags, mode),) = made
    assert mode == 0o600 and flags & os.O_CREAT and flags & os.O_EXCL


@pytest.mark.skipif(not hasattr(os, "posix_fallocate"), reason="the ring's room is reserved with posix_fallocate")
def test_no_room_for_the_ring_is_a_clear_error_at_the_start(tmp_path):
    """The ring's memory is reserved when the recorder starts: no room (here the file size limit, below the
    ring's size) is an error then, naming the size, the folder and the reason, not a SIGBUS mid-recording."""
    import resource

    from myolearn.io.rosbag.segments import disk_problem

    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (2**19, hard))  # CPython ignores SIGXFSZ: an EFBIG error instead
    try:
        with pytest.raises(RecorderError) as got:
            Ring(tmp_path / "s", 1.0, 2**20, 0, timeout=5.0)
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
    e = got.value
    base = Path("/dev/shm") if Path("/dev/shm").is_dir() else Path(tempfile.gettempdir())
    problem = disk_problem(OSError(errno.EFBIG, os.strerror(errno.EFBIG)))
    assert str(e) == f"no room for the recorder's buffer of 1048576 bytes in {base}: {problem} (lower buffer_bytes)"
    assert e.path == base and e.problem == problem and problem.startswith("file size limit reached")
    assert not [p for p in base.iterdir() if p.name.startswith(f"myolearn-recorder-{os.getpid()}-")]  # removed


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the writer's state from /proc")
def test_a_stopped_writer_never_blocks_the_recording_process_while_the_ring_has_room(tmp_path):
    """Each record's note goes through a pipe: it holds the notes of 20,000 small records (the ring's room), so
    handing them to a writer that is not reading (stopped here) does not block the caller."""
    import threading

    ring = Ring(tmp_path / "s", 100.0, 16 * 2**20, 0, timeout=5.0)
    _declare(ring, "/v", "array")
    done = threading.Event()

    def hand_over() -> None:
        for k in range(20_000):
            ring.put("array", 0, k * 1e-3, b"", np.full(1, float(k)), "/v")
        done.set()

    os.kill(ring.pid, signal.SIGSTOP)
    _wait_until(lambda: _state(ring.pid) == "T", "the writer to stop")
    worker = threading.Thread(target=hand_over, daemon=True)
    worker.start()
    try:
        finished = done.wait(30.0)
    finally:
        os.kill(ring.pid, signal.SIGCONT)
        worker.join(60.0)
    assert finished and ring.waits == 0, "the caller blocked on the note pipe"
    assert ring.close() == 20_000
    assert [int(m.data[0]) for m in Playback(tmp_path / "s" / "segment_00000")] == list(range(20_000))


@pytest.mark.skipif(not Path("/proc/self/fd").exists(), reason="reads the writer's files from /proc")
def test_the_writer_process_does_not_hold_the_terminal(tmp_path):
    """The writer's standard input is /dev/null: it never shares a terminal the session reads keys from (here
    this process's standard input is a pipe while the writer starts)."""
    r, w = os.pipe()
    saved = os.dup(0)
    os.dup2(r, 0)
    try:
        ring = Ring(tmp_path / "s", 1.0, 2**20, 0, timeout=5.0)
    finally:
        os.dup2(saved, 0)
        for fd in (saved, r, w):
            os.close(fd)
    try:
        assert os.readlink(f"/proc/{ring.pid}/fd/0") == "/dev/null"
    finally:
        ring.close()


def test_a_writer_that_does_not_start_is_an_error_and_leaves_nothing_behind(tmp_path, monkeypatch):
    """A writer process that never answers (stopped here as soon as it is started; the clock made to run so
    that the 60 s pass at once) is killed, and the recorder says it did not start; no file, pipe or process
    is left."""
    import subprocess

    started: list[subprocess.Popen] = []

    class Stopped(subprocess.Popen):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            os.kill(self.pid, signal.SIGSTOP)
            started.append(self)

    fds = set(os.listdir("/proc/self/fd"))
    now = [time.monotonic()]

    def clock() -> float:
        now[0] += 61.0
        return now[0]

    with monkeypatch.context() as m:
        m.setattr(subprocess, "Popen", Stopped)
        m.setattr(time, "monotonic", clock)
        with pytest.raises(RecorderError, match=r"^the recorder's writer process did not start within 60 s$"):
            Ring(tmp_path / "s", 1.0, 2**20, 0, timeout=5.0)
    (proc,) = started
    assert proc.returncode == -signal.SIGKILL  # killed and reaped
    assert set(os.listdir("/proc/self/fd")) <= fds
    shm = Path("/dev/shm") if Path("/dev/shm").is_dir() else Path(tempfile.gettempdir())
    assert not [p for p in shm.iterdir() if p.name.startswith(f"myolearn-recorder-{os.getpid()}-")]


@pytest.mark.skipif(not hasattr(os, "getsid"), reason="process sessions")
def test_the_writer_runs_in_a_session_of_its_own(tmp_path):
    """The writer leads its own session and process group: a hang-up of the session's terminal, or a signal to
    the recording's process group, does not reach it, so it still finishes what was handed over."""
    ring = Ring(tmp_path / "s", 1.0, 2**20, 0, timeout=5.0)
    try:
        assert os.getsid(ring.pid) == ring.pid == os.getpgid(ring.pid) != os.getpgid(0)
    finally:
        ring.close()


@pytest.mark.skipif(not hasattr(os, "posix_fallocate"), reason="RLIMIT_FSIZE and EFBIG as on Linux")
def test_the_writer_processs_failure_reaches_the_recorder_whole(tmp_path):
    """The writer process fails on the disk (its file size limit, inherited at its start, below a segment's
    size): the recorder raises the writer's own error, its message, file and problem as the writer made them,
    and every later call raises that same error."""
    import resource

    from myolearn.io.rosbag.segments import disk_problem

    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (3 << 19, hard))  # the writer inherits it; this process not for long
    try:
        rec = Recorder(tmp_path / "s", segment_seconds=1.25, writer="process", buffer_bytes=2**20)
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
    rec.add_stream("/v", "array")
    rec.add_stream("/cam", "image")
    with pytest.raises(RecorderError) as got:
        for k in range(200):  # ten messages a segment: three segments of small ones, then 230 kB frames too
            rec.array("/v", k * 0.125, [k])
            if k >= 30:
                rec.image("/cam", k * 0.125, np.full((240, 320, 3), k % 251, np.uint8))
        rec.flush()
    e = got.value
    failed = tmp_path / "s" / "segment_00003" / "segment_00003.mcap"
    problem = disk_problem(OSError(errno.EFBIG, os.strerror(errno.EFBIG)))
    assert (e.path, e.problem) == (failed, problem)
    assert (
        str(e)
        == f"recording failed writing {failed}: {problem}; the segments before segment_00003 are closed and readable"
    )
    for call in (lambda: rec.image("/cam", 99.0, np.zeros((2, 2, 3), np.uint8)), rec.flush, rec.close):
        with pytest.raises(RecorderError) as again:
            call()
        assert again.value is e
    assert len(Playback(tmp_path / "s").paths) == 3
    assert rec._ring._proc.returncode == 1  # the writer ended as failed (status 1), quietly


def test_a_durable_rings_writer_reports_both_its_counts(tmp_path):
    """The writer's last report carries the messages written and the segments flushed, each its own number."""
    ring = Ring(tmp_path / "s", 1.0, 2**20, 0, timeout=5.0, durable=True)
    _declare(ring, "/v", "array")
    for k in range(7):
        ring.put("array", 0, 0.5 * k, b"", np.full(1, float(k)), "/v")  # 0 .. 3 s: four segments
    assert ring.close() == 7 and ring.synced == 4


@pytest.mark.parametrize("writer", ["inline", "thread", "process"])
def test_a_closed_recorder_stays_closed(tmp_path, writer):
    """close is idempotent, and a message after it is an error naming the recording, never lost in silence."""
    rec = Recorder(tmp_path / "s", writer=writer)
    rec.add_stream("/v", "array")
    rec.array("/v", 0.0, [1.0])
    rec.close()
    rec.close()
    with pytest.raises(RuntimeError, match=f"the recorder of {tmp_path / 's'} is closed"):
        rec.array("/v", 1.0, [2.0])
    assert [m.data.tolist() for m in Playback(tmp_path / "s")] == [[1.0]]


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the writer's state from /proc")
def test_a_writer_that_does_not_finish_in_time_is_named_and_killed(tmp_path):
    """close waits ``timeout`` s for the writer to finish (stopped here): then it says so and kills it, leaving
    no process behind; a ring that was handed nothing reports 0 messages."""
    empty = Ring(tmp_path / "e", 1.0, 2**20, 0, timeout=5.0)
    assert empty.close() == 0
    ring = Ring(tmp_path / "s", 1.0, 2**20, 0, timeout=5.0)
    os.kill(ring.pid, signal.SIGSTOP)
    _wait_until(lambda: _state(ring.pid) == "T", "the writer to stop")
    with pytest.raises(RecorderError, match=r"^the recorder's writer process did not finish writing within 0.2 s$"):
        ring.close(timeout=0.2)
    assert ring._proc.returncode == -signal.SIGKILL  # killed and reaped


def test_an_unexpected_failure_of_the_writer_process_is_named_with_its_type(tmp_path):
    """A failure of the writer that is not the disk's (here a declaration whose metadata is not the list the writer
    expects) reaches the recorder as an error naming the exception, with no file or disk problem."""
    ring = Ring(tmp_path / "s", 1.0, 2**20, 0, timeout=5.0)
    ring.put("declare", 0, 0.0, json.dumps({"not": "a list"}).encode(), None, "/v")
    with pytest.raises(RecorderError) as got:
        ring.flush()
    assert str(got.value) == "the recorder's writer failed: KeyError: 0"
    assert got.value.path is None and got.value.problem == str(got.value)  # no disk problem: the message
    with pytest.raises(RecorderError):
        ring.close()
