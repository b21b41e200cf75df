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
data up to at most one second before the kill.

:class:`Playback` reads a session folder, a single rosbag2 bag (MCAP or
sqlite3) or a ROS 1 ``.bag`` and yields the messages in time order, as fast
as possible or at the recorded pace.
"""

from __future__ import annotations

import json
import os
import platform
import queue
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


class Recorder:
    """Record streams into a session folder of one-second rosbag2/MCAP segments.

    Parameters
    ----------
    folder : the session folder (created; must not already hold a session).
    metadata : JSON-serialisable facts about the run (configuration, seeds...).
    segment_seconds : length of a segment in recorded time.
    background : serialise and write in a thread, so that a real-time loop
        never waits on the disk (messages are queued; :meth:`close` drains
        the queue; an error in the writer is raised by the next call).

    Use as a context manager, or call :meth:`close`. Times are seconds on
    any clock (usually ``time.time()`` or the loop's), stored as ns.
    """

    def __init__(self, folder: str | os.PathLike, metadata: dict[str, Any] | None = None,
                 segment_seconds: float = 1.0, background: bool = False) -> None:
        self.folder = Path(folder)
        if (self.folder / "session.json").exists():
            raise FileExistsError(f"{self.folder} already holds a recording session")
        self.folder.mkdir(parents=True, exist_ok=True)
        if not segment_seconds > 0:
            raise ValueError(f"segment_seconds must be > 0, got {segment_seconds}")
        self.segment_seconds = float(segment_seconds)
        meta = {"format": "myolearn-session", "version": 1, "myolearn": __version__,
                "python": platform.python_version(), "numpy": np.__version__, "created": time.time(),
                "segment_seconds": self.segment_seconds, **(metadata or {})}
        tmp = self.folder / ".session.json.tmp"
        tmp.write_text(json.dumps(meta, indent=2, default=str))
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, self.folder / "session.json")
        self.streams: dict[str, tuple[str, str | None]] = {}
        self._writer = None
        self._conns: dict[str, Any] = {}
        self._seg_start: float | None = None
        self._seg = 0
        self.messages = 0
        self._queue: queue.Queue | None = None
        self._error: BaseException | None = None
        if background:
            self._queue = queue.Queue()
            self._thread = threading.Thread(target=self._drain, name="myolearn-recorder", daemon=True)
            self._thread.start()

    def flush(self) -> None:
        """Wait until every queued message is written (no-op without ``background``)."""
        if self._queue is not None:
            self._queue.join()

    def _drain(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                self._queue.task_done()
                return
            try:
                self._store(*item)
            except BaseException as e:  # kept for the caller
                self._error = e
            finally:
                self._queue.task_done()

    # ------------------------------------------------------------------ streams
    def add_stream(self, topic: str, kind: str, labels: Sequence[str] | None = None) -> None:
        """Declare a stream: ``kind`` is "joint_state", "array", "image" or "event"."""
        if kind not in _MSGTYPE:
            raise ValueError(f"kind must be one of {sorted(_MSGTYPE)}, got {kind!r}")
        if not topic.startswith("/"):
            raise ValueError(f"topic must start with '/', got {topic!r}")
        if topic in self.streams:
            raise ValueError(f"stream {topic!r} already declared")
        self.streams[topic] = (kind, None if labels is None else ",".join(labels))
        if self._writer is not None:
            self._connect(topic)

    def _connect(self, topic: str) -> None:
        kind, _ = self.streams[topic]
        self._conns[topic] = self._writer.add_connection(topic, _MSGTYPE[kind], typestore=_typestore())

    def _open(self, t: float) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer

        path = self.folder / f"segment_{self._seg:05d}"
        self._writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._conns = {}
        for topic in self.streams:
            self._connect(topic)
        self._seg_start = t

    def _roll(self, t: float) -> None:
        if self._writer is None:
            self._open(t)
        elif t - self._seg_start >= self.segment_seconds:
            self._writer.close()
            self._seg += 1
            self._open(t)

    def _write(self, topic: str, t: float, msg) -> None:
        if self._error is not None:
            raise RuntimeError(f"the recorder's writer failed: {self._error}") from self._error
        if topic not in self.streams:
            raise KeyError(f"stream {topic!r} was not declared (add_stream)")
        if not np.isfinite(t):
            raise ValueError(f"time of a {topic!r} message is not finite")
        self.messages += 1
        if self._queue is not None:
            self._queue.put((topic, t, msg))
        else:
            self._store(topic, t, msg)

    def _store(self, topic: str, t: float, msg) -> None:
        self._roll(t)
        kind, _ = self.streams[topic]
        self._writer.write(self._conns[topic], int(round(t * 1e9)), _typestore().serialize_cdr(msg, _MSGTYPE[kind]))

    @staticmethod
    def _header(t: float):
        T = _typestore().types
        ns = int(round(t * 1e9))
        return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
                                        frame_id="")

    # ------------------------------------------------------------------ messages
    def joint_state(self, topic: str, t: float, names: Sequence[str], position, velocity=None, effort=None) -> None:
        """Joint angles (rad) and optionally velocities (rad/s) and efforts."""
        T = _typestore().types
        pos = np.asarray(position, dtype=np.float64)
        vel = np.asarray([] if velocity is None else velocity, dtype=np.float64)
        eff = np.asarray([] if effort is None else effort, dtype=np.float64)
        self._write(topic, t, T["sensor_msgs/msg/JointState"](header=self._header(t), name=list(names), position=pos,
                                                              velocity=vel, effort=eff))

    def array(self, topic: str, t: float, values) -> None:
        """A vector of channel values; the stream's labels name them in the layout."""
        T = _typestore().types
        v = np.asarray(values, dtype=np.float64).ravel()
        labels = self.streams.get(topic, ("", None))[1] or ""
        dim = T["std_msgs/msg/MultiArrayDimension"](label=labels, size=len(v), stride=len(v))
        self._write(topic, t, T["std_msgs/msg/Float64MultiArray"](
            layout=T["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0), data=v))

    def image(self, topic: str, t: float, frame: np.ndarray) -> None:
        """An RGB camera frame (height x width x 3, uint8)."""
        f = np.array(frame, copy=True, order="C")  # the caller may reuse its buffer
        if f.ndim != 3 or f.shape[2] != 3 or f.dtype != np.uint8:
            raise ValueError(f"frame must be height x width x 3 uint8 (RGB), got {f.dtype} {f.shape}")
        T = _typestore().types
        self._write(topic, t, T["sensor_msgs/msg/Image"](header=self._header(t), height=f.shape[0], width=f.shape[1],
                                                          encoding="rgb8", is_bigendian=0, step=f.shape[1] * 3,
                                                          data=f.reshape(-1)))

    def event(self, topic: str, t: float, text: str) -> None:
        """A text event (a cue, a key press)."""
        self._write(topic, t, _typestore().types["std_msgs/msg/String"](data=str(text)))

    def close(self) -> None:
        """Write what is queued, finalise the open segment."""
        if self._queue is not None:
            self._queue.put(None)
            self._thread.join()
            self._queue = None
        if self._writer is not None:
            self._writer.close()
            self._writer = None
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
