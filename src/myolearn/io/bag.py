"""Recording every stream to rosbag2 (MCAP storage) and playing it back, through ``rosbags``.

A recording session is a folder::

    session.json          the run's metadata (configuration, versions, seeds), written first
    segment_00000/        a complete rosbag2 bag (metadata.yaml + .mcap) of about one second
    segment_00001/
    ...

Messages use standard ROS 2 types so that ROS 2 tools open every segment:
``sensor_msgs/msg/JointState`` (joint names, positions, velocities, efforts),
``std_msgs/msg/Float64MultiArray`` whose layout's dimension label names the
channels (comma separated: EMG, rewards, predictions, commands),
``sensor_msgs/msg/Image`` (``rgb8``) for camera frames and
``std_msgs/msg/String`` for events (cues, key presses).

Crash safety: a rosbag2 bag is finalised (its metadata.yaml and the MCAP
summary written) only when it is closed, so the recorder closes a segment
and starts the next every ``segment_seconds`` (1 s). After a ``kill -9``
every closed segment reads back and at most the open one is lost: the
data up to at most one second before the kill. With a writer process
(``background="process"``), a ``kill -9`` of the recording process loses
nothing it handed over: the writer sees its pipe close, writes the rest and
finalises the open segment.

Real time: with ``background="process"`` a call only copies the message
into a shared-memory ring (a frame of 640 x 480 RGB in about 0.5 ms) and
writes 12 bytes to a pipe; building the ROS messages, serialising them
and the MCAP writing happen in a writer process at SCHED_IDLE, so the
loop's process has no other thread competing for the interpreter lock.

:class:`Playback` reads a session folder, a single rosbag2 bag (MCAP or
sqlite3) or a ROS 1 ``.bag`` and yields the messages in time order, as fast
as possible or at the recorded pace.
"""

from __future__ import annotations

import json
import mmap
import os
import platform
import queue
import signal
import struct
import tempfile
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__

__all__ = ["Recorder", "Playback", "Message"]

_TYPES = None


def _typestore():
    global _TYPES
    if _TYPES is None:
        from rosbags.typesys import Stores, get_typestore

        _TYPES = get_typestore(Stores.ROS2_HUMBLE)
    return _TYPES


_MSGTYPE = {"joint_state": "sensor_msgs/msg/JointState", "array": "std_msgs/msg/Float64MultiArray",
            "image": "sensor_msgs/msg/Image", "event": "std_msgs/msg/String"}
_CODE = {"declare": 0, "joint_state": 1, "array": 2, "image": 3, "event": 4}
_KIND = {v: k for k, v in _CODE.items()}
_REC = struct.Struct("<BxHId")  # a ring record's header: kind code, topic index, meta length, time (s)
_NOTE = struct.Struct("<qI")  # a notification: the record's absolute start in the ring, its length


def _header(t: float):
    T = _typestore().types
    ns = int(round(t * 1e9))
    return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
                                    frame_id="")


_COMPRESSIONS = {"jpeg": ("JPEG", {"quality": 90}), "png": ("PNG", {"compress_level": 1})}


def _msgtype(kind: str, compression: str | None) -> str:
    return "sensor_msgs/msg/CompressedImage" if compression else _MSGTYPE[kind]


def _ros_message(kind: str, labels: str | None, t: float, meta: Any, payload: Any, compression: str | None = None):
    """The ROS 2 message for one recorded item (see :meth:`Recorder._submit` for ``meta`` and ``payload``)."""
    T = _typestore().types
    if kind == "joint_state":
        pos, vel, eff = payload
        return T["sensor_msgs/msg/JointState"](header=_header(t), name=list(meta), position=pos, velocity=vel,
                                               effort=eff)
    if kind == "array":
        dim = T["std_msgs/msg/MultiArrayDimension"](label=labels or "", size=len(payload), stride=len(payload))
        return T["std_msgs/msg/Float64MultiArray"](layout=T["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0),
                                                   data=payload)
    if kind == "image" and compression:
        import io

        from PIL import Image

        fmt, options = _COMPRESSIONS[compression]
        out = io.BytesIO()
        Image.fromarray(np.ascontiguousarray(payload), mode="RGB").save(out, format=fmt, **options)
        # image_transport's convention for the format: "<raw encoding>; <format> compressed <encoding>"
        return T["sensor_msgs/msg/CompressedImage"](header=_header(t), format=f"rgb8; {compression} compressed rgb8",
                                                    data=np.frombuffer(out.getbuffer(), dtype=np.uint8))
    if kind == "image":
        h, w = payload.shape[:2]
        return T["sensor_msgs/msg/Image"](header=_header(t), height=h, width=w, encoding="rgb8", is_bigendian=0,
                                          step=w * 3, data=payload.reshape(-1))
    return T["std_msgs/msg/String"](data=str(meta))


class _Segments:
    """The writing side: messages into one-second rosbag2/MCAP segments (used by one thread or process)."""

    def __init__(self, folder: Path, segment_seconds: float, durable: bool = False) -> None:
        self.folder, self.segment_seconds, self.durable = folder, segment_seconds, durable
        self.streams: dict[str, tuple[str, str | None, str | None]] = {}
        self._writer = None
        self._conns: dict[str, Any] = {}
        self._seg_start = 0.0
        self._seg = 0
        self.written = 0

    def declare(self, topic: str, kind: str, labels: str | None, compression: str | None = None) -> None:
        self.streams[topic] = (kind, labels, compression)
        if self._writer is not None:
            self._connect(topic)

    def _connect(self, topic: str) -> None:
        kind, _, compression = self.streams[topic]
        self._conns[topic] = self._writer.add_connection(topic, _msgtype(kind, compression), typestore=_typestore())

    def _open(self, t: float) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer

        self._writer = Writer(self.folder / f"segment_{self._seg:05d}", version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._conns = {}
        for topic in self.streams:
            self._connect(topic)
        self._seg_start = t

    def write(self, kind: str, topic: str, t: float, meta: Any, payload: Any) -> None:
        if self._writer is None:
            self._open(t)
        elif t - self._seg_start >= self.segment_seconds:
            self._finish()
            self._seg += 1
            self._open(t)
        _, labels, compression = self.streams[topic]
        msg = _ros_message(kind, labels, t, meta, payload, compression)
        self._writer.write(self._conns[topic], int(round(t * 1e9)),
                           _typestore().serialize_cdr(msg, _msgtype(kind, compression)))
        self.written += 1

    def _finish(self) -> None:
        """Close the open segment; with ``durable``, flushed to the disk (its files, its folder, the session's)."""
        path = self._writer.path
        self._writer.close()
        self._writer = None
        if self.durable:
            for f in (*sorted(path.iterdir()), path, self.folder):
                fd = os.open(f, os.O_RDONLY)
                try:
                    os.fsync(fd)
                finally:
                    os.close(fd)

    def close(self) -> None:
        if self._writer is not None:
            self._finish()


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
        tag, body = bytes(buf[:1]), bytes(buf[5:5 + n])
        del buf[:5 + n]
        yield tag, body


def _lower_priority(priority: str | int) -> None:
    """Run below the real-time loop: ``"idle"`` (SCHED_IDLE: only when a core is otherwise idle, never
    preempting the loop; nice 19 where there is no SCHED_IDLE) or a nice increment."""
    if priority == "idle":
        try:
            os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
            return
        except (AttributeError, OSError):
            priority = 19
    try:
        os.nice(int(priority))
    except OSError:
        pass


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
variables. (The thread and synchronous modes serialise in the caller's
process, whose malloc is the caller's to set.)
"""


def _writer_env() -> dict[str, str]:
    env = dict(os.environ)
    for k, v in WRITER_MALLOC.items():
        env.setdefault(k, v)
    return env


def _writer_main(spec: str) -> None:
    """The recorder's writer process (``spec``: JSON from :class:`_Ring`).

    It reads record notes from its pipe and writes the records from the
    shared ring into segments; after each it reports how far it has
    consumed. When the recorder's end of the pipe closes, because the
    recorder closed or its process died (even by ``kill -9``), it writes
    everything handed over, finalises the open segment, reports and exits.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the recorder decides when to stop
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    cfg = json.loads(spec)
    rx, back, capacity = cfg["rx"], cfg["back"], cfg["capacity"]
    _lower_priority(cfg["priority"])
    if cfg["cpus"] is not None:
        os.sched_setaffinity(0, cfg["cpus"])
    segs = _Segments(Path(cfg["folder"]), cfg["segment_seconds"], cfg["durable"])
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
            del notes[:len(notes) // _NOTE.size * _NOTE.size]
            if done is not None:
                _report(back, _frame(b"C", done.to_bytes(8, "little")))
    except BaseException as e:
        _report(back, _frame(b"E", f"{type(e).__name__}: {e}".encode()))
        raise
    finally:
        try:
            segs.close()
        finally:
            del ring
            try:
                mm.close()
            except BufferError:  # a failed record's views live on in the traceback: the exit unmaps it
                pass
    _report(back, _frame(b"D", segs.written.to_bytes(8, "little")))


def _report(fd: int, frame: bytes) -> None:
    try:
        os.write(fd, frame)
    except OSError:  # the recorder has gone (killed): nobody to tell
        pass


def _write_record(segs: _Segments, topics: list[str], mm: mmap.mmap, ring: np.ndarray, o: int, n: int) -> None:
    code, idx, mlen, t = _REC.unpack_from(mm, o)
    m = o + _REC.size
    p = m + _pad8(mlen)
    kind = _KIND[code]
    raw = mm[m:m + mlen]
    meta = raw.decode() if kind == "event" else json.loads(raw) if mlen else None
    if kind == "declare":
        topics.append(meta[0])
        segs.declare(*meta)
        return
    body = ring[p:o + n]
    payload: Any = None
    if kind == "array":
        payload = body.view(np.float64)
    elif kind == "joint_state":
        v = body.view(np.float64)
        a, b = meta[1], meta[1] + meta[2]
        payload, meta = (v[:a], v[a:b], v[b:]), meta[0]
    elif kind == "image":
        payload = body.reshape(meta[0], meta[1], 3)
    segs.write(kind, topics[idx], t, meta, payload)  # serialising copies the record out of the ring


def _pad8(n: int) -> int:
    return (n + 7) & ~7


class _Ring:
    """The recorder's end of the shared-memory hand-off to its writer process.

    Records (a 16-byte header, JSON metadata padded to 8 bytes, the raw
    payload) lie back to back in a ring of ``capacity`` bytes, each starting
    on 8 bytes and never wrapping (one that does not fit before the end
    starts at 0). The writer is sent each record's position and length
    through a pipe (the wake-up, and a synchronisation point); it answers
    through another how far it has consumed. When the ring is full the
    recorder waits (counted in :attr:`waits`): nothing handed over is dropped.
    The writer's reports are read when space runs short, at flush and close,
    and every ``_POLL_EVERY`` calls, so a writer's failure is raised within
    that many calls (a writer that has gone fails the very next one: its
    pipe is broken).
    """

    _POLL_EVERY = 16

    def __init__(self, folder: Path, segment_seconds: float, capacity: int, priority: str | int,
                 timeout: float, cpus: list[int] | None = None, durable: bool = False) -> None:
        import fcntl
        import subprocess
        import sys

        self.capacity, self.timeout = int(capacity), float(timeout)
        self.waits = 0
        self._calls = 0
        self._head = 0
        self._consumed = 0
        self._written: int | None = None
        self._inbox = bytearray()
        path = _shm_path()
        fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_RDWR, 0o600)
        try:
            os.ftruncate(fd, self.capacity)
            os.close(fd)
            self._mm = _map(path, self.capacity)
            self._ring = np.frombuffer(self._mm, dtype=np.uint8)
            self._ring[::mmap.PAGESIZE] = 0  # every page mapped for writing now, not in the loop
            rx, self._tx = os.pipe()
            self._back, back_tx = os.pipe()
            try:
                fcntl.fcntl(self._tx, fcntl.F_SETPIPE_SZ, 1 << 20)  # room for ~87,000 notes
            except (AttributeError, OSError):
                pass
            os.set_blocking(self._back, False)
            spec = json.dumps({"shm": str(path), "capacity": self.capacity, "folder": str(folder),
                               "segment_seconds": segment_seconds, "priority": priority, "cpus": cpus,
                               "durable": durable, "rx": rx,
                               "back": back_tx})
            code = "import sys; from myolearn.io.bag import _writer_main; _writer_main(sys.argv[1])"
            self._proc = subprocess.Popen([sys.executable, "-c", code, spec], pass_fds=(rx, back_tx),
                                          stdin=subprocess.DEVNULL, start_new_session=True, env=_writer_env())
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
                self._written = int.from_bytes(body, "little")
            elif tag == b"E":
                raise RuntimeError(f"the recorder's writer failed: {body.decode(errors='replace')}")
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
                raise RuntimeError(f"the recorder's writer process did not {what} within {timeout:g} s")
            select.select([self._back], [], [], min(left, 0.5))

    def poll(self) -> None:
        """:meth:`check` every ``_POLL_EVERY`` calls (each is a system call, a cold one after a sleep)."""
        self._calls += 1
        if self._calls >= self._POLL_EVERY:
            self._calls = 0
            self.check()

    def check(self) -> None:
        """Read the writer's reports; raise if it has failed or ended."""
        if any(t == b"X" for t, _ in self._receive()):
            raise self._ended()

    def _ended(self) -> RuntimeError:
        return RuntimeError(f"the recorder's writer process has ended (exit code {self._proc.poll()})")

    def _space(self, end: int, topic: str) -> None:
        self.waits += 1
        deadline = time.monotonic() + self.timeout
        while end - self._consumed > self.capacity:
            if time.monotonic() > deadline:
                raise RuntimeError(f"the recorder's writer has not freed buffer space for {self.timeout:g} s "
                                   f"(writing {topic!r}): the disk is too slow for the recorded streams")
            time.sleep(0.0005)
            self.check()

    def put(self, kind: str, index: int, t: float, meta: bytes, payload: np.ndarray | None, topic: str) -> None:
        n = _REC.size + _pad8(len(meta)) + (0 if payload is None else payload.nbytes)
        if n > self.capacity:
            raise ValueError(f"a {topic!r} message of {n} bytes is larger than the recorder's buffer "
                             f"({self.capacity} bytes): raise buffer_bytes")
        start = self._head
        if start % self.capacity + n > self.capacity:  # does not fit before the end: start at 0
            start += self.capacity - start % self.capacity
        if start + n - self._consumed > self.capacity:
            self._space(start + n, topic)
        o = start % self.capacity
        _REC.pack_into(self._mm, o, _CODE[kind], index, len(meta), t)
        m = o + _REC.size
        self._mm[m:m + len(meta)] = meta
        if payload is not None:
            self._ring[m + _pad8(len(meta)):o + n] = payload.reshape(-1).view(np.uint8)
        self._head = _pad8(start + n)  # first: a call interrupted after the note must not let the next overwrite
        try:
            os.write(self._tx, _NOTE.pack(start, n))
        except OSError:  # a broken pipe: the writer has gone
            self.check()
            raise self._ended() from None

    def flush(self) -> None:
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
            os.close(self._back)
            del self._ring
            self._mm.close()
        return int(self._written or 0)


class Recorder:
    """Record streams into a session folder of one-second rosbag2/MCAP segments.

    Parameters
    ----------
    folder : the session folder (created; must not already hold a session).
    metadata : JSON-serialisable facts about the run (configuration, seeds...).
    segment_seconds : length of a segment in recorded time.
    background : where messages are serialised and written:

        - ``False``: in the calling thread, at once.
        - ``"process"`` (or ``True``): in a writer process. Each call copies
          the message into a shared-memory ring (``buffer_bytes``) and
          returns; the writer builds the ROS messages and writes the
          segments at ``writer_priority``. The real-time configuration: the
          loop's process has no other thread to share the interpreter lock
          with, and the writer never preempts the loop. A ``kill -9`` of the
          recording process loses nothing handed over: the writer sees its
          end close, writes the rest and finalises the open segment. Ctrl-C
          does not reach the writer (its own session): the recorder decides.
        - ``"thread"``: in a writer thread of this process (messages are
          copied and queued). It competes with the loop for the interpreter
          lock: at 200 Hz with a camera it causes occasional overruns.

        An error in a writer is raised by a later call (with a writer
        process, within 16 calls).
    buffer_bytes : the shared ring's size (``"process"``; 64 MiB hold 2.4 s
        of 640 x 480 RGB video at 30 fps); when it is full a call waits for
        the writer (counted in :attr:`waits`) and after ``writer_timeout``
        seconds raises.
    writer_priority : ``"idle"`` (the default: Linux SCHED_IDLE, the writer
        runs only on otherwise idle core time, so with every core saturated
        by other work it falls behind and the ring fills) or a nice
        increment (0-19) for a writer that must share busy cores.
    writer_cpus : the CPUs the writer process may run on (Linux; None: any):
        those the real-time loop is not pinned to (``FixedRateLoop(cpu=...)``
        in :mod:`myolearn.runtime`), so that neither waits for the other.
    durable : flush each closed segment to the disk (fsync of its files and
        folders), so that it survives a power cut as well as a crash; it
        costs the writer a disk flush per segment (keep it in the
        background with ``background="process"``).

    Use as a context manager, or call :meth:`close`. Times are seconds on
    any clock (usually ``time.time()`` or the loop's), stored as ns.
    """

    def __init__(self, folder: str | os.PathLike, metadata: dict[str, Any] | None = None,
                 segment_seconds: float = 1.0, background: bool | str = False, *,
                 buffer_bytes: int = 64 * 2**20, writer_priority: str | int = "idle",
                 writer_cpus: Sequence[int] | None = None, writer_timeout: float = 10.0,
                 durable: bool = False) -> None:
        self.folder = Path(folder)
        if (self.folder / "session.json").exists():
            raise FileExistsError(f"{self.folder} already holds a recording session")
        if not segment_seconds > 0:
            raise ValueError(f"segment_seconds must be > 0, got {segment_seconds}")
        mode = {False: "inline", True: "process", "process": "process", "thread": "thread"}.get(background)
        if mode is None:
            raise ValueError(f"background must be False, True, 'process' or 'thread', got {background!r}")
        if mode == "process" and not buffer_bytes >= 2**20:
            raise ValueError(f"buffer_bytes must be at least 1 MiB, got {buffer_bytes}")
        if writer_cpus is not None:
            writer_cpus = sorted(int(c) for c in writer_cpus)
            avail = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else set()
            if not writer_cpus or not set(writer_cpus) <= avail:
                raise ValueError(f"writer_cpus must be a non-empty subset of the CPUs available here "
                                 f"{sorted(avail)}, got {writer_cpus}")
        if not (writer_priority == "idle" or (isinstance(writer_priority, int) and 0 <= writer_priority <= 19)):
            raise ValueError(f"writer_priority must be 'idle' or a nice increment 0-19, got {writer_priority!r}")
        self.folder.mkdir(parents=True, exist_ok=True)
        self.segment_seconds = float(segment_seconds)
        self.mode = mode
        meta = {"format": "myolearn-session", "version": 1, "myolearn": __version__,
                "python": platform.python_version(), "numpy": np.__version__, "created": time.time(),
                "segment_seconds": self.segment_seconds, **(metadata or {})}
        tmp = self.folder / ".session.json.tmp"
        tmp.write_text(json.dumps(meta, indent=2, default=str))
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, self.folder / "session.json")
        self.streams: dict[str, tuple[str, str | None]] = {}
        self._index: dict[str, int] = {}
        self.messages = 0
        self._closed = False
        self._error: BaseException | None = None
        self._segments: _Segments | None = None
        self._queue: queue.Queue | None = None
        self._ring: _Ring | None = None
        if mode == "process":
            self._ring = _Ring(self.folder, self.segment_seconds, buffer_bytes, writer_priority, writer_timeout,
                               writer_cpus, durable)
        else:
            self._segments = _Segments(self.folder, self.segment_seconds, durable)
            if mode == "thread":
                self._queue = queue.Queue()
                self._thread = threading.Thread(target=self._drain, name="myolearn-recorder", daemon=True)
                self._thread.start()

    @property
    def writer_pid(self) -> int | None:
        """The writer process's id (``background="process"``), else None."""
        return None if self._ring is None else self._ring._proc.pid

    @property
    def waits(self) -> int:
        """How many calls had to wait for the writer process to free buffer space."""
        return 0 if self._ring is None else self._ring.waits

    def flush(self) -> None:
        """Wait until every message handed over is written (no-op when not in the background)."""
        if self._queue is not None:
            self._queue.join()
        if self._ring is not None:
            self._ring.flush()

    def _drain(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                self._queue.task_done()
                return
            try:
                if item[0] == "declare":
                    self._segments.declare(*item[1:])
                else:
                    self._segments.write(*item)
            except BaseException as e:  # kept for the caller
                self._error = e
            finally:
                self._queue.task_done()

    # ------------------------------------------------------------------ streams
    def add_stream(self, topic: str, kind: str, labels: Sequence[str] | None = None,
                   compression: str | None = None) -> None:
        """Declare a stream: ``kind`` is "joint_state", "array", "image" or "event".

        ``labels`` name an array's channels. ``compression`` (images only):
        None for ``sensor_msgs/msg/Image`` (rgb8, 0.92 MB per 640 x 480
        frame), or "jpeg" (quality 90, lossy, about a tenth of that) or "png"
        (lossless) for ``sensor_msgs/msg/CompressedImage``, encoded by the
        writer (in the writer process with ``background="process"``).
        """
        if kind not in _MSGTYPE:
            raise ValueError(f"kind must be one of {sorted(_MSGTYPE)}, got {kind!r}")
        if compression is not None and (kind != "image" or compression not in _COMPRESSIONS):
            raise ValueError(f"compression must be None or one of {sorted(_COMPRESSIONS)}, for an image stream; "
                             f"got {compression!r} for a {kind!r} stream")
        if not topic.startswith("/"):
            raise ValueError(f"topic must start with '/', got {topic!r}")
        if topic in self.streams:
            raise ValueError(f"stream {topic!r} already declared")
        self._check()
        lab = None if labels is None else ",".join(labels)
        self.streams[topic] = (kind, lab)
        self._index[topic] = len(self._index)
        if self._ring is not None:
            self._ring.put("declare", 0, 0.0, json.dumps([topic, kind, lab, compression]).encode(), None, topic)
        elif self._queue is not None:
            self._queue.put(("declare", topic, kind, lab, compression))
        else:
            self._segments.declare(topic, kind, lab, compression)

    def _check(self) -> None:
        if self._closed:
            raise RuntimeError(f"the recorder of {self.folder} is closed")
        if self._error is not None:
            raise RuntimeError(f"the recorder's writer failed: {self._error}") from self._error
        if self._ring is not None:
            self._ring.poll()

    def _submit(self, kind: str, topic: str, t: float, meta: Any, payload: Any) -> None:
        """Hand one message over. ``meta``: joint names (joint_state), the text (event) or None;
        ``payload``: float64 values (array), ``(position, velocity, effort)`` (joint_state), an
        h x w x 3 uint8 frame (image) or None (event). Arrays must be the recorder's own copies."""
        self._check()
        got = self.streams.get(topic)
        if got is None:
            raise KeyError(f"stream {topic!r} was not declared (add_stream)")
        if got[0] != kind:
            raise ValueError(f"stream {topic!r} was declared as {got[0]!r}, not {kind!r}")
        t = float(t)
        if not np.isfinite(t):
            raise ValueError(f"time of a {topic!r} message is not finite")
        if self._ring is not None:
            idx = self._index[topic]
            if kind == "array":
                self._ring.put(kind, idx, t, b"", payload, topic)
            elif kind == "joint_state":
                m = json.dumps([list(meta), len(payload[0]), len(payload[1])]).encode()
                self._ring.put(kind, idx, t, m, np.concatenate(payload), topic)
            elif kind == "image":
                self._ring.put(kind, idx, t, json.dumps(payload.shape[:2]).encode(), payload, topic)
            else:
                self._ring.put(kind, idx, t, str(meta).encode(), None, topic)
        elif self._queue is not None:
            self._queue.put((kind, topic, t, meta, payload))
        else:
            self._segments.write(kind, topic, t, meta, payload)
        self.messages += 1

    # ------------------------------------------------------------------ messages
    def joint_state(self, topic: str, t: float, names: Sequence[str], position, velocity=None, effort=None) -> None:
        """Joint angles (rad) and optionally velocities (rad/s) and efforts."""
        arrays = tuple(np.array([] if v is None else v, dtype=np.float64).ravel() for v in (position, velocity, effort))
        self._submit("joint_state", topic, t, [str(n) for n in names], arrays)

    def array(self, topic: str, t: float, values) -> None:
        """A vector of channel values; the stream's labels name them in the layout."""
        self._submit("array", topic, t, None, np.array(values, dtype=np.float64).ravel())  # a copy: buffers get reused

    def image(self, topic: str, t: float, frame: np.ndarray) -> None:
        """An RGB camera frame (height x width x 3, uint8)."""
        f = np.asarray(frame)
        if f.ndim != 3 or f.shape[2] != 3 or f.dtype != np.uint8:
            raise ValueError(f"frame must be height x width x 3 uint8 (RGB), got {f.dtype} {f.shape}")
        if self._ring is None:
            f = np.array(f, copy=True, order="C")  # queued or written later: the caller may reuse its buffer
        else:
            f = np.ascontiguousarray(f)  # copied into the ring at once
        self._submit("image", topic, t, None, f)

    def event(self, topic: str, t: float, text: str) -> None:
        """A text event (a cue, a key press)."""
        self._submit("event", topic, t, str(text), None)

    def close(self) -> None:
        """Write what was handed over and finalise the open segment (idempotent)."""
        if self._closed:
            return
        self._closed = True
        if self._ring is not None:
            self._ring.close()
        if self._queue is not None:
            self._queue.put(None)
            self._thread.join()
            self._queue = None
        if self._segments is not None:
            self._segments.close()
        if self._error is not None:
            raise RuntimeError(f"the recorder's writer failed: {self._error}") from self._error

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass(frozen=True)
class Message:
    """One played-back message: topic, time (s) and its content as plain values."""

    topic: str
    t: float
    kind: str
    data: Any  # ndarray for arrays and images, dict for joint states, str for events
    labels: list[str] | None = None


def _decode(msgtype: str, msg) -> tuple[str, Any, list[str] | None]:
    if msgtype.endswith("JointState"):
        return "joint_state", {"name": list(msg.name), "position": np.asarray(msg.position),
                               "velocity": np.asarray(msg.velocity), "effort": np.asarray(msg.effort)}, None
    if msgtype.endswith("Float64MultiArray"):
        lab = msg.layout.dim[0].label if msg.layout.dim else ""
        return "array", np.asarray(msg.data), (lab.split(",") if lab else None)
    if msgtype.endswith("CompressedImage"):
        import io

        from PIL import Image

        with Image.open(io.BytesIO(np.asarray(msg.data, dtype=np.uint8).tobytes())) as im:
            return "image", np.asarray(im.convert("RGB")), None
    if msgtype.endswith("msg/Image"):
        return "image", np.asarray(msg.data, dtype=np.uint8).reshape(msg.height, msg.width, -1), None
    if msgtype.endswith("String"):
        return "event", str(msg.data), None
    return "other", msg, None


class Playback:
    """Messages of a recording in time order.

    ``source``: a session folder from :class:`Recorder` (its complete
    segments; a segment left open by a crash is skipped and counted in
    :attr:`skipped`), a rosbag2 bag folder (MCAP or sqlite3), or a ROS 1
    ``.bag`` file. ``topics`` restricts what is read.
    """

    def __init__(self, source: str | os.PathLike, topics: Sequence[str] | None = None) -> None:
        self.source = Path(source)
        if not self.source.exists():
            raise FileNotFoundError(f"{self.source}: no such recording")
        self.topics = None if topics is None else set(topics)
        self.skipped: list[Path] = []
        self.metadata: dict[str, Any] = {}
        if (self.source / "session.json").exists():
            self.metadata = json.loads((self.source / "session.json").read_text())
            segs = sorted(p for p in self.source.glob("segment_*") if p.is_dir())
            self.paths = [p for p in segs if (p / "metadata.yaml").exists()]
            self.skipped = [p for p in segs if not (p / "metadata.yaml").exists()]
        else:
            self.paths = [self.source]

    def __iter__(self) -> Iterator[Message]:
        return self.messages()

    def messages(self, paced: bool = False, speed: float = 1.0) -> Iterator[Message]:
        """Yield messages in time order; ``paced`` sleeps to keep the recorded timing (x ``speed``)."""
        from rosbags.highlevel import AnyReader

        t_wall0 = t_rec0 = None
        for path in self.paths:
            with AnyReader([path], default_typestore=_typestore()) as r:
                conns = [c for c in r.connections if self.topics is None or c.topic in self.topics]
                for conn, ts, raw in r.messages(connections=conns):
                    t = ts / 1e9
                    if paced:
                        if t_wall0 is None:
                            t_wall0, t_rec0 = time.monotonic(), t
                        wait = (t - t_rec0) / speed - (time.monotonic() - t_wall0)
                        if wait > 0:
                            time.sleep(wait)
                    kind, data, labels = _decode(conn.msgtype, r.deserialize(raw, conn.msgtype))
                    yield Message(conn.topic, t, kind, data, labels)
