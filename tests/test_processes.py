"""The helper-process kit (:mod:`myolearn.processes`): framing, the shared ring, spawning, the child's setup.

The ring is checked against a model of its own (a FIFO and the bytes each record takes, laid out by hand),
the framing against the frames themselves cut anywhere, the child's setup by reading it back in a real
child (its affinity, scheduler, name, environment), and the parent-death watch by killing a real parent.
"""

from __future__ import annotations

import json
import mmap
import os
import select
import signal
import subprocess
import sys
import textwrap
from collections import deque
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from myolearn.processes import (
    HEAP_ENV,
    ONE_THREAD,
    FrameError,
    Frames,
    Ring,
    exit_reason,
    frame,
    lower_priority,
    run_on,
    send_frame,
    spawn,
    start_process,
)

# ------------------------------------------------------------------------------------------------ framing
frames_st = st.lists(st.tuples(st.binary(min_size=1, max_size=1), st.binary(max_size=300)), max_size=12)


@given(frames_st, st.lists(st.integers(0, 4000), max_size=8))
def test_frames_cut_anywhere_are_read_whole_and_in_order(frames, cuts):
    stream = b"".join(frame(t, b) for t, b in frames)
    assert len(stream) == sum(5 + len(b) for _, b in frames)
    reader, got, at = Frames("test"), [], 0
    for cut in sorted(c % (len(stream) + 1) for c in cuts) + [len(stream)]:
        got += reader.feed(stream[at:cut])
        at = cut
    assert got == frames and reader.pending == 0
    reader.end()  # ended between frames: nothing to say


@given(frames_st.filter(bool), st.integers(1, 10_000))
def test_a_stream_that_ends_inside_a_frame_is_called_truncated(frames, cut):
    stream = b"".join(frame(t, b) for t, b in frames)
    bounds = set(np.cumsum([0] + [5 + len(b) for _, b in frames]).tolist())
    cut = cut % len(stream)
    if cut in bounds:
        cut += 1  # (a frame is at least 5 bytes: one in is inside it)
    reader = Frames("the test's pipe")
    got = reader.feed(stream[:cut])
    assert got == frames[: len(got)] and reader.pending == cut - sum(5 + len(b) for _, b in got)
    with pytest.raises(FrameError, match=r"the test's pipe: the stream ended .*(truncated|header)"):
        reader.end()


def test_an_oversize_frame_is_refused_at_its_header_naming_the_stream():
    reader = Frames("the camera's reports", limit=100)
    assert reader.feed(frame(b"R", b"x" * 100)) == [(b"R", b"x" * 100)]  # at the limit: taken
    with pytest.raises(FrameError, match=r"the camera's reports: a b'E' frame of 101 bytes is over the limit of 100"):
        reader.feed(b"E" + (101).to_bytes(4, "little"))  # refused before its body has come
    with pytest.raises(FrameError, match="over the limit of 8 bytes"):
        frame(b"C", b"123456789", limit=8)
    with pytest.raises(ValueError, match="one byte"):
        frame(b"CC")


def test_send_frame_writes_a_frame_larger_than_the_pipe_whole_and_says_when_the_reader_has_gone():
    import threading

    rx, tx = os.pipe()
    body = os.urandom(300_000)  # several times a pipe's buffer: many writes
    got: list = []
    reader = Frames("pipe", limit=1 << 20)

    def read() -> None:
        while chunk := os.read(rx, 1 << 16):
            got.extend(reader.feed(chunk))

    th = threading.Thread(target=read)
    th.start()
    assert send_frame(tx, b"D", body)
    os.close(tx)
    th.join(30)
    assert got == [(b"D", body)]
    os.close(rx)
    rx, tx = os.pipe()
    os.close(rx)
    assert send_frame(tx, b"C") is False  # EPIPE: nobody to tell, no exception
    os.close(tx)


# ------------------------------------------------------------------------------------------------ the ring
def _ring(capacity: int, told: bool = False) -> tuple[mmap.mmap, Ring, Ring]:
    """A producer's and a consumer's ring over the same (anonymous, shared) memory."""
    mm = mmap.mmap(-1, Ring.footprint(capacity))
    return mm, Ring.create(mm, capacity, told=told), Ring.create(mm, capacity, told=told)


class _Model:
    """The ring by hand: where each record lies (absolute positions), what the consumer has freed."""

    def __init__(self, capacity: int) -> None:
        self.cap, self.head, self.freed = capacity, 0, 0
        self.fifo: deque = deque()

    def put(self, kind: int, data: bytes) -> bool:
        n = 8 + -(-len(data) // 8) * 8
        off = self.head % self.cap
        start = self.head if off + n <= self.cap else self.head + self.cap - off
        # the bytes [start, start + n) were last written a lap before: free if the consumer is past them, or
        # (a record sent to the start) when nothing is left to read at all
        if n > self.cap or not (start + n - self.cap <= self.freed or (start != self.head and self.freed == self.head)):
            return False
        self.head = start + n
        self.fifo.append((kind, data, self.head))
        return True

    def take(self, limit: int) -> list:
        out = [self.fifo.popleft() for _ in range(min(limit, len(self.fifo)))]
        if out:
            self.freed = out[-1][2]  # the consumer frees what it has read, up to the end of the last
        return [(kind, data) for kind, data, _ in out]


@settings(max_examples=150, deadline=None)
@given(
    st.sampled_from([64, 128, 1024]),
    st.lists(
        st.one_of(
            st.tuples(st.just("put"), st.integers(1, 2**32 - 1), st.integers(0, 1100)),
            st.tuples(st.just("take"), st.integers(1, 5)),
        ),
        max_size=80,
    ),
)
def test_the_ring_keeps_order_and_content_and_refuses_exactly_when_full(capacity, ops):
    """Random puts (any size, to over the ring's) and partial reads, the consumer often behind and the records
    crossing the end lap after lap: each put is taken exactly when the model has room, every record read back
    is the one put, in order."""
    mm, prod, cons = _ring(capacity)
    model = _Model(capacity)
    rng = np.random.default_rng(len(ops))
    for op in ops:
        if op[0] == "put":
            data = rng.integers(0, 256, op[2], dtype=np.uint8).tobytes()
            want = model.put(op[1], data)
            assert prod.put(op[1], data) == want, (model.head, model.freed, len(data))
            assert prod.head == model.head
        else:
            got = cons.take(op[1])
            want = model.take(op[1])
            assert got == want
            if not model.fifo:
                assert not cons.pending()
    assert cons.take(1 << 30) == model.take(1 << 30)


def test_a_full_ring_refuses_without_writing_and_takes_again_once_read():
    mm, prod, cons = _ring(64)
    assert prod.put(1, b"a" * 24) and prod.put(2, b"b" * 24)  # 32 + 32: exactly full
    before = bytes(prod.buf)
    assert not prod.put(3, b"c")  # full: nothing written, nothing published
    assert bytes(prod.buf) == before and cons.published() == 64
    assert cons.take(1) == [(1, b"a" * 24)]
    assert prod.put(3, b"c" * 16)  # into the freed first 32 bytes: a lap on
    assert not prod.put(4, b"d")
    assert cons.take() == [(2, b"b" * 24), (3, b"c" * 16)]
    assert not prod.put(5, b"e" * 57)  # larger than the ring: refused, not raised
    with pytest.raises(ValueError, match="does not fit a ring of 64 bytes"):
        prod.reserve(57)


def test_a_record_longer_than_the_rest_and_than_the_start_goes_to_the_start_of_an_empty_ring():
    """The consumer at the head (ring empty) at offset 40 of 128: a record of 96 bytes does not fit before the
    end and covers offset 40 too: it goes to the start at once (nothing is left to read), and the consumer is
    sent there. Then a skip while the consumer is behind it: read in order once it catches up."""
    mm, prod, cons = _ring(128)
    assert prod.put(1, b"x" * 32) and cons.take() == [(1, b"x" * 32)]  # head and freed at 40
    assert prod.put(2, bytes(range(88)))  # 96 bytes: [128, 224), covering 40
    assert cons.take() == [(2, bytes(range(88)))]
    # now the consumer behind: records to the end, a skip, and the next lap's short of the marker
    assert prod.put(3, b"p" * 16) and prod.put(4, b"q" * 40)  # [224, 248), then a skip at 248 to [256, 304)
    assert prod.put(5, b"r" * 8)  # [304, 320)
    assert prod.put(6, b"s" * 80) is False  # 88 bytes: a skip at 320 to [384, 472), where 3-5 are not all read
    assert cons.take(1) == [(3, b"p" * 16)]
    assert cons.take() == [(4, b"q" * 40), (5, b"r" * 8)]
    assert prod.put(6, b"s" * 80)  # all read: [384, 472)
    assert not prod.put(7, b"t" * 8)  # [472, 488) were the skip's a lap before: free once 6 is read, not before
    assert cons.take() == [(6, b"s" * 80)]
    assert prod.put(7, b"t" * 8) and cons.take() == [(7, b"t" * 8)]


def test_a_told_ring_reads_only_up_to_what_it_was_told_and_frees_only_what_it_was_told():
    mm, prod, cons = _ring(64, told=True)
    o = prod.reserve(8)
    prod.buf[o : o + 8] = np.frombuffer(b"12345678", dtype=np.uint8)
    first = prod.commit(7, 8)
    assert prod.put(8, b"abc")
    with pytest.raises(ValueError, match="give upto"):
        list(cons.records())
    assert [(k, bytes(cons.buf[o : o + n])) for k, o, n in cons.records(first)] == [(7, b"12345678")]
    assert cons.release() == first
    assert prod.put(9, b"z" * 24) and not prod.put(10, b"y" * 8)  # the consumer's cell says 16, but nobody told
    prod.freed_to(first)
    assert prod.put(10, b"y" * 8)
    told = prod.head
    assert [(k, bytes(cons.buf[o : o + n])) for k, o, n in cons.records(told)] == [
        (8, b"abc"),
        (9, b"z" * 24),
        (10, b"y" * 8),
    ]


# ------------------------------------------------------------------------------------------------ the child
def _report_affinity(conn, cpus, priority) -> None:
    run_on(cpus)
    lower_priority(priority)
    conn.send(
        {
            "cpus": sorted(os.sched_getaffinity(0)),
            "idle": os.sched_getscheduler(0) == os.SCHED_IDLE,
            "threads": {k: os.environ.get(k) for k in ONE_THREAD},
        }
    )


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="CPU affinity is Linux's")
def test_a_worker_runs_on_the_cpus_given_below_the_loop_with_one_thread_per_pool():
    import multiprocessing as mp

    cpu = max(os.sched_getaffinity(0))
    p, conn = start_process(mp.get_context("spawn"), _report_affinity, ([cpu], "idle"), "myolearn-test")
    try:
        assert conn.poll(60), "the worker did not answer"
        got = conn.recv()
    finally:
        p.join(30)
    assert got["cpus"] == [cpu] and got["idle"]
    assert got["threads"] == {k: os.environ.get(k, v) for k, v in ONE_THREAD.items()}
    assert p.exitcode == 0 and exit_reason(p.exitcode) == "exited with status 0"
    with pytest.raises(ValueError, match="no CPUs"):
        run_on([])


_REPORT = """
import json, os, sys
comm = open("/proc/self/comm").read().strip()
print(json.dumps({"comm": comm, "env": dict(os.environ), "sid": os.getsid(0), "pid": os.getpid()}))
"""


@pytest.mark.skipif(not Path("/proc/self/comm").exists(), reason="reads the child's name from /proc")
def test_spawn_names_the_child_and_gives_it_its_environment_in_a_session_of_its_own(tmp_path, monkeypatch):
    script = tmp_path / "report.py"
    script.write_text(_REPORT)
    monkeypatch.setenv("MYOLEARN_TEST_SECRET", "s3cret")
    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "123")  # already set: kept
    proc = spawn(
        "runpy:run_path",
        str(script),
        name="myolearn-test-name-too-long",
        drop_env=("MYOLEARN_TEST_SECRET",),
        heap=True,
        stdout=subprocess.PIPE,
    )
    out, _ = proc.communicate(timeout=60)
    got = json.loads(out)
    assert got["comm"] == "myolearn-test-n"  # 15 bytes: the kernel's limit
    assert "MYOLEARN_TEST_SECRET" not in got["env"]
    assert got["env"]["MALLOC_TRIM_THRESHOLD_"] == "123"
    assert got["env"]["MALLOC_MMAP_THRESHOLD_"] == HEAP_ENV["MALLOC_MMAP_THRESHOLD_"]
    assert got["sid"] == got["pid"] != os.getsid(0)  # its own session: a Ctrl-C to ours does not reach it
    assert proc.returncode == 0
    with pytest.raises(ValueError, match="package.module:function"):
        spawn("runpy.run_path", str(script))


_PARENT = """
import os, signal, subprocess, sys
child = subprocess.Popen([sys.executable, "-c", sys.argv[1], str(os.getpid())], stdout=sys.stdout)
signal.pause()
"""
_CHILD = """
import os, signal, sys
from myolearn.processes import die_with_parent
die_with_parent(int(sys.argv[1]))
print(os.getpid(), flush=True)
signal.pause()
"""


@pytest.mark.skipif(not hasattr(os, "pidfd_open"), reason="waits on the child's pidfd (Linux 5.3)")
def test_a_child_dies_when_its_parent_is_killed():
    """The child is not ours (our child's child): its end is waited for on its pidfd, an event, not a sleep."""
    parent = subprocess.Popen([sys.executable, "-c", textwrap.dedent(_PARENT), _CHILD], stdout=subprocess.PIPE)
    pid = None
    try:
        ready, _, _ = select.select([parent.stdout], [], [], 60)
        assert ready, "the child did not start"
        pid = int(parent.stdout.readline())  # printed after die_with_parent: the watch is set
        fd = os.pidfd_open(pid)
        try:
            os.kill(parent.pid, signal.SIGKILL)
            parent.wait(30)
            gone, _, _ = select.select([fd], [], [], 30)
            assert gone, "the child outlived its parent by 30 s"
        finally:
            os.close(fd)
    finally:
        parent.kill()
        parent.wait()
        if pid is not None:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def test_a_child_whose_parent_ended_before_the_watch_exits_at_once():
    """The race: the parent gone before PR_SET_PDEATHSIG was set (getppid is not it): exit status 1 at once."""
    code = "from myolearn.processes import die_with_parent; die_with_parent(1); print('still here')"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 1 and "still here" not in done.stdout
    done = subprocess.run(
        [sys.executable, "-c", f"{code.replace('(1)', '(' + str(os.getpid()) + ')')}"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0 and "still here" in done.stdout  # its parent alive: it goes on


def test_exit_reason_words():
    assert exit_reason(None) == "still running"
    assert exit_reason(-9) == "killed by SIGKILL"
    assert exit_reason(3) == "exited with status 3"
    assert exit_reason(-200) == "killed by signal 200"
