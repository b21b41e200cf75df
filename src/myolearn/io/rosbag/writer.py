"""The recorder's writer process and the shared-memory ring that feeds it.

The recording process (:class:`Ring`) copies each message into a ring of
shared memory and writes a 12-byte note (where, how long) to a pipe; the
writer process (:func:`writer_main`) reads the notes, builds and
serialises the ROS messages from the ring and writes the segments at a
low priority, and answers through another pipe how far it has consumed,
or that it failed (:class:`~.segments.RecorderError`, with the file and
the reason) or finished. When the recording process's end of the pipe
closes, because it closed the recorder or died (even by ``kill -9``), the
writer writes everything handed over, finalises the open segment and exits.
"""

from __future__ import annotations

import json
import mmap
import os
import signal
import struct
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ...processes import lower_priority
from .segments import RecorderError, SegmentWriter, disk_problem

__all__ = ["Ring", "writer_main", "WRITER_MALLOC", "CODES"]

CODES = {"declare": 0, "joint_state": 1, "array": 2, "image": 3, "event": 4, "compressed_image": 5}
"""A ring record's kind code."""
_KIND = {v: k for k, v in CODES.items()}
_REC = struct.Struct("<BxHId")  # a ring record's header: kind code, topic index, meta length, time (s)
_NOTE = struct.Struct("<qI")  # a notification: the record's absolute start in the ring, its length

WRITER_MALLOC = {"MALLOC_MMAP_THRESHOLD_": str(16 << 20), "MALLOC_TRIM_THRESHOLD_": str(64 << 20)}
"""glibc's malloc settings for the writer process (unless the environment sets them).

Each camera frame passes through a few buffers of its size (the message,
its CDR serialisation, the MCAP chunk). By default glibc maps every
allocation of over 128 KiB afresh and returns it to the kernel when freed,
so each frame's buffers are new pages: about 17,000 page faults a second at
30 frames of 640 x 480 (measured), each a zeroed page and, on a virtual
machine, often a page the host must back again. Served from the heap and
kept there (allocations up to 16 MiB, up to 64 MiB of free heap kept), the
same pages are reused: about 100 faults a second, and the writer's CPU time
falls from about 11 % of a core to 6-8 %. Other C libraries ignore these
variables. (The thread and inline writers serialise in the caller's
process, whose malloc is the caller's to set.)
"""


def _shm_path() -> Path:
    base = Path("/dev/shm") if Path("/dev/shm").is_dir() else Path(tempfile.gettempdir())
    return base / f"myolearn-recorder-{os.getpid()}-{time.monotonic_ns()}"


def _map(path: str | Path, size: int) -> mmap.mmap:
    flags = mmap.MAP_SHARED | getattr(mmap, "MAP_POPULATE", 0)  # populated: no page faults in the loop
    with open(path, "r+b") as f:
        return mmap.mmap(f.fileno(), size, flags=flags)


def _frame(tag: bytes, body: bytes = b"") -> bytes:
    return tag + len(body).to_bytes(4, "little") + body


def _unframe(buf: bytearray) -> Iterator[tuple[bytes, bytes]]:
    """Complete (tag, body) frames at the head of ``buf`` (removed from it)."""
    while len(buf) >= 5:
        n = int.from_bytes(buf[1:5], "little")
        if len(buf) < 5 + n:
            return
        tag, body = bytes(buf[:1]), bytes(buf[5 : 5 + n])
        del buf[: 5 + n]
        yield tag, body


def _pad8(n: int) -> int:
    return (n + 7) & ~7


def _writer_env() -> dict[str, str]:
    env = dict(os.environ)
    for k, v in WRITER_MALLOC.items():
        env.setdefault(k, v)
    return env


def _report(fd: int, frame: bytes) -> None:
    try:
        os.write(fd, frame)
    except OSError:  # the recorder has gone (killed): nobody to tell
        pass


def _failure(e: BaseException) -> bytes:
    if isinstance(e, RecorderError):
        body = {"message": str(e), "path": None if e.path is None else str(e.path), "problem": e.problem}
    else:
        body = {"message": f"the recorder's writer failed: {type(e).__name__}: {e}", "path": None, "problem": None}
    return _frame(b"E", json.dumps(body).encode())


def writer_main(spec: str) -> None:
    """The writer process (``spec``: JSON from :class:`Ring`): notes in, segments out, reports back.

    SIGINT and SIGTERM are ignored (the recorder decides when to stop) and
    so is SIGXFSZ, so that a file past ``RLIMIT_FSIZE`` is an EFBIG error,
    reported, rather than the writer's death.
    """
    for sig in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGXFSZ", None)):
        if sig is not None:
            signal.signal(sig, signal.SIG_IGN)
    cfg = json.loads(spec)
    rx, back, capacity = cfg["rx"], cfg["back"], cfg["capacity"]
    lower_priority(cfg["priority"])
    if cfg["cpus"] is not None:
        os.sched_setaffinity(0, cfg["cpus"])
    segs = SegmentWriter(Path(cfg["folder"]), cfg["segment_seconds"], cfg["durable"])
    mm = _map(cfg["shm"], capacity)
    ring = np.frombuffer(mm, dtype=np.uint8)
    topics: list[str] = []
    notes = bytearray()
    os.write(back, _frame(b"R"))
    try:
        while True:
            chunk = os.read(rx, 1 << 16)
            if not chunk:  # the recorder closed, or died
                break
            notes += chunk
            done = None
            for k in range(len(notes) // _NOTE.size):
                start, n = _NOTE.unpack_from(notes, k * _NOTE.size)
                _write_record(segs, topics, mm, ring, start % capacity, n)
                done = _pad8(start + n)
            del notes[: len(notes) // _NOTE.size * _NOTE.size]
            if done is not None:
                _report(back, _frame(b"C", done.to_bytes(8, "little")))
        segs.close()
    except RecorderError as e:  # the disk: reported; the open segment is abandoned, the closed ones are whole
        _report(back, _failure(e))
        raise SystemExit(1) from None  # quietly: the recorder raises it
    except BaseException as e:
        _report(back, _failure(e))
        raise
    finally:
        del ring
        try:
            mm.close()
        except BufferError:  # a failed record's views live on in the traceback: the exit unmaps it
            pass
    _report(back, _frame(b"D", segs.written.to_bytes(8, "little") + segs.synced.to_bytes(8, "little")))


def _write_record(segs: SegmentWriter, topics: list[str], mm: mmap.mmap, ring: np.ndarray, o: int, n: int) -> None:
    code, idx, mlen, t = _REC.unpack_from(mm, o)
    m = o + _REC.size
    p = m + _pad8(mlen)
    kind = _KIND[code]
    raw = mm[m : m + mlen]
    meta = raw.decode() if kind in ("event", "compressed_image") else json.loads(raw) if mlen else None
    if kind == "declare":
        topics.append(meta[0])
        segs.declare(*meta)
        return
    body = ring[p : o + n]
    payload: Any = None
    if kind == "array":
        payload = body.view(np.float64)
    elif kind == "joint_state":
        v = body.view(np.float64)
        a, b = meta[1], meta[1] + meta[2]
        payload, meta = (v[:a], v[a:b], v[b:]), meta[0]
    elif kind == "image":
        payload = body.reshape(meta[0], meta[1], 3)
    elif kind == "compressed_image":
        payload = body
    segs.write(kind, topics[idx], t, meta, payload)  # serialising copies the record out of the ring


class Ring:
    """The recording process's end of the shared-memory hand-off to its writer process.

    Records (a 16-byte header, metadata padded to 8 bytes, the raw payload)
    lie back to back in a ring of ``capacity`` bytes, each starting on 8
    bytes and never wrapping (one that does not fit before the end starts at
    0). The writer is sent each record's position and length through a pipe
    (the wake-up, and a synchronisation point); it answers through another
    how far it has consumed. When the ring is full the caller waits (counted
    in :attr:`waits`) up to ``timeout`` s: nothing handed over is dropped.
    The writer's reports are read when space runs short, at flush and close,
    and every ``_POLL_EVERY`` calls; a writer that has stopped (it stops at
    once on a failure) fails the very next call, its pipe being broken.
    """

    _POLL_EVERY = 16

    def __init__(
        self,
        folder: Path,
        segment_seconds: float,
        capacity: int,
        priority: str | int,
        timeout: float,
        cpus: list[int] | None = None,
        durable: bool = False,
    ) -> None:
        import fcntl
        import subprocess
        import sys

        self.capacity, self.timeout = int(capacity), float(timeout)
        self.waits = 0
        self._calls = 0
        self._head = 0
        self._consumed = 0
        self._written: int | None = None
        self.synced = 0  # segments the writer flushed to the disk (durable), known once it has finished
        self._inbox = bytearray()
        path = _shm_path()
        fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_RDWR, 0o600)
        try:
            try:
                if hasattr(os, "posix_fallocate"):
                    os.posix_fallocate(fd, 0, self.capacity)  # no room: an error now, not a SIGBUS in the loop
                os.ftruncate(fd, self.capacity)
            except OSError as e:
                raise RecorderError(
                    f"no room for the recorder's buffer of {self.capacity} bytes in {path.parent}: "
                    f"{disk_problem(e)} (lower buffer_bytes)",
                    path.parent,
                    disk_problem(e),
                ) from e
            finally:
                os.close(fd)
            self._mm = _map(path, self.capacity)
            self._ring = np.frombuffer(self._mm, dtype=np.uint8)
            self._ring[:: mmap.PAGESIZE] = 0  # every page mapped for writing now, not in the loop
            rx, self._tx = os.pipe()
            self._back, back_tx = os.pipe()
            try:
                fcntl.fcntl(self._tx, fcntl.F_SETPIPE_SZ, 1 << 20)  # room for ~87,000 notes
            except (AttributeError, OSError):
                pass
            os.set_blocking(self._back, False)
            spec = json.dumps(
                {
                    "shm": str(path),
                    "capacity": self.capacity,
                    "folder": str(folder),
                    "segment_seconds": segment_seconds,
                    "priority": priority,
                    "cpus": cpus,
                    "durable": durable,
                    "rx": rx,
                    "back": back_tx,
                }
            )
            code = "import sys; from myolearn.io.rosbag.writer import writer_main; writer_main(sys.argv[1])"
            self._proc = subprocess.Popen(
                [sys.executable, "-c", code, spec],
                pass_fds=(rx, back_tx),
                stdin=subprocess.DEVNULL,
                start_new_session=True,
                env=_writer_env(),
            )
            os.close(rx)
            os.close(back_tx)
            try:
                self._wait_for(b"R", 60.0, "start")
            except BaseException:
                self._proc.kill()
                self._proc.wait()
                os.close(self._tx)
                os.close(self._back)
                raise
        finally:
            path.unlink(missing_ok=True)  # both ends have it mapped; nothing is left behind

    @property
    def pid(self) -> int:
        return self._proc.pid

    def _receive(self) -> list[tuple[bytes, bytes]]:
        while True:
            try:
                chunk = os.read(self._back, 1 << 16)
            except BlockingIOError:
                break
            if not chunk:
                self._inbox += _frame(b"X")  # the writer's end closed: it has ended
                break
            self._inbox += chunk
        got = []
        for tag, body in _unframe(self._inbox):
            if tag == b"C":
                self._consumed = int.from_bytes(body, "little")
            elif tag == b"D":
                self._written = int.from_bytes(body[:8], "little")
                self.synced = int.from_bytes(body[8:16], "little")
            elif tag == b"E":
                e = json.loads(body)
                raise RecorderError(e["message"], e["path"], e["problem"])
            got.append((tag, body))
        return got

    def _wait_for(self, tag: bytes, timeout: float, what: str) -> None:
        import select

        deadline = time.monotonic() + timeout
        while True:
            tags = [t for t, _ in self._receive()]
            if tag in tags:
                return
            if b"X" in tags:
                raise self._ended()
            left = deadline - time.monotonic()
            if left <= 0:
                raise RecorderError(f"the recorder's writer process did not {what} within {timeout:g} s")
            select.select([self._back], [], [], min(left, 0.5))

    def poll(self) -> None:
        """:meth:`check` every ``_POLL_EVERY`` calls (each is a system call, a cold one after a sleep)."""
        self._calls += 1
        if self._calls >= self._POLL_EVERY:
            self._calls = 0
            self.check()

    def check(self) -> None:
        """Read the writer's reports; raise if it has failed or ended.

        The end is seen either way: its report pipe closing or the process having exited (a kernel
        may show a killed process as exited before it releases the pipes it held).
        """
        if any(t == b"X" for t, _ in self._receive()) or self._proc.poll() is not None:
            raise self._ended()

    def _ended(self) -> RecorderError:
        code = self._proc.poll()
        if code is None:  # its pipe closed just before it exits
            try:
                code = self._proc.wait(1.0)
            except Exception:
                pass
        return RecorderError(f"the recorder's writer process has ended (exit code {code})")

    def _space(self, upto: int, topic: str) -> None:
        """Wait until the writer has consumed every record before the absolute position ``upto``."""
        self.waits += 1
        deadline = time.monotonic() + self.timeout
        while upto > self._consumed:
            if time.monotonic() > deadline:
                raise RecorderError(
                    f"the recorder's writer has not freed buffer space for {self.timeout:g} s "
                    f"(writing {topic!r}): the disk is too slow for the recorded streams"
                )
            time.sleep(0.0005)
            self.check()

    def put(self, kind: str, index: int, t: float, meta: bytes, payload: np.ndarray | None, topic: str) -> None:
        """Copy one record into the ring and notify the writer (waits while the ring is full)."""
        n = _REC.size + _pad8(len(meta)) + (0 if payload is None else payload.nbytes)
        if n > self.capacity:
            raise ValueError(
                f"a {topic!r} message of {n} bytes is larger than the recorder's buffer "
                f"({self.capacity} bytes): raise buffer_bytes"
            )
        start = self._head
        if start % self.capacity + n > self.capacity:  # does not fit before the end: start at 0
            start += self.capacity - start % self.capacity
        # its bytes were last used a lap before; the records there, and only those, must have been consumed
        # (none lies at or past the head: a record skipped to the ring's start needs only the ring empty)
        need = min(start + n - self.capacity, self._head)
        if need > self._consumed:
            self._space(need, topic)
        o = start % self.capacity
        _REC.pack_into(self._mm, o, CODES[kind], index, len(meta), t)
        m = o + _REC.size
        self._mm[m : m + len(meta)] = meta
        if payload is not None:
            self._ring[m + _pad8(len(meta)) : o + n] = payload.reshape(-1).view(np.uint8)
        self._head = _pad8(start + n)  # first: a call interrupted after the note must not let the next overwrite
        try:
            os.write(self._tx, _NOTE.pack(start, n))
        except OSError:  # a broken pipe: the writer has gone
            self.check()
            raise self._ended() from None

    def flush(self) -> None:
        """Wait until the writer has consumed every record handed over."""
        while self._consumed < self._head:
            time.sleep(0.001)
            self.check()

    def close(self, timeout: float = 60.0) -> int:
        """Hand over the end and wait for the writer to finalise; the number of messages it wrote."""
        os.close(self._tx)
        try:
            self._wait_for(b"D", timeout, "finish writing")
            self._proc.wait(timeout)
        finally:
            if self._proc.poll() is None:
                self._proc.kill()
                self._proc.wait()
            os.close(self._back)
            del self._ring
            self._mm.close()
        return int(self._written or 0)
