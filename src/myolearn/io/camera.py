"""The camera source: frames decoded and classified by colour in a process of their own (OpenCV).

The Vasan and Pilarski learners take the object class a camera sees (a webcam at 50 fps in the
paper: HSV pixel counts -> an integer class). The control loop (30-200 Hz) never touches video: a
:class:`CameraProcess`, started by :func:`myolearn.processes.spawn` in its own session (a Ctrl-C to the terminal
does not reach it) at a lower priority, reads frames from a V4L2 device (``0``, ``"0"`` or
``"/dev/video0"``), a video file (at its own frame rate times ``speed``, or as fast as possible,
looping or not) or the image topic of a recording (a myolearn session folder, a rosbag2 bag or a
ROS 1 ``.bag``; ``sensor_msgs/Image`` or ``CompressedImage`` through ``rosbags``' AnyReader, at
the recorded pace times ``speed``). It classifies each frame with a ``ColourClassifier`` (after
downscaling it to ``classify_width`` pixels: the classifier costs about 3 ms at 160 x 120 and 60 ms
at 640 x 480), JPEG-encodes it (a recorded JPEG passes through unchanged) and publishes it into
shared memory: a header under a seqlock (frame number, decode time, class, confidence, JPEG length,
counters) and the JPEG in one of two slots.

The loop's side reads the header in O(1) without a system call (:meth:`CameraProcess.latest`,
about 0.3 us): a torn read (the writer mid-update) is retried a few times, then the last consistent
value is returned, so a call never waits for the camera. The seqlock relies on stores becoming
visible in program order (x86-64). A thread blocked on the camera's report pipe (it wakes at start,
at the end of a file and when the process dies) marks a dead process, so the next ``latest()``
raises :class:`CameraError`. The camera process ends when its parent does (even by ``kill -9``):
it watches its end of a pipe from the parent, in its pacing waits and once per frame.

Times are seconds on ``time.monotonic()`` (CLOCK_MONOTONIC, the same in every process). The
camera process itself is :mod:`myolearn.io._camera_worker`.
"""

from __future__ import annotations

import json
import math
import mmap
import os
import sys
import threading
from pathlib import Path
from typing import Any

from ..config import load_config
from ..processes import FrameError, Frames, shm_path, spawn
from ._camera_worker import (
    _FAST,
    _HEAD,
    _HEADER_BYTES,
    _SEQ,
    CameraError,
    ColourCalibration,
    calibration_of,
    classifier_from,
    fit_rendered,
    load_calibration,
    save_calibration,
)

__all__ = [
    "CameraProcess",
    "CameraError",
    "ColourCalibration",
    "calibration_of",
    "classifier_from",
    "save_calibration",
    "load_calibration",
    "fit_rendered",
]


def _kind(source: int | str | os.PathLike) -> tuple[str, int | str, str]:
    """(kind, what OpenCV or rosbags opens, its name); a missing path raises FileNotFoundError."""
    if isinstance(source, bool) or not isinstance(source, (int, str, os.PathLike)):
        raise TypeError(f"camera source must be a device index or path, a video file or a recording, got {source!r}")
    if isinstance(source, int) or (isinstance(source, str) and source.isdigit()):
        dev = f"/dev/video{int(source)}"
        if sys.platform.startswith("linux") and not Path(dev).exists():
            raise FileNotFoundError(f"camera device {int(source)}: there is no {dev}")
        return "device", int(source), dev
    p = Path(source)
    if not p.exists():
        raise FileNotFoundError(f"camera source {str(p)!r}: no such file, folder or device")
    kind = "device" if str(p).startswith("/dev/") else "recording" if p.is_dir() or p.suffix == ".bag" else "file"
    return kind, str(p), str(p)


class CameraProcess:
    """A camera (device, video file or recording) decoded and classified in a process of its own.

    Parameters
    ----------
    source : a V4L2 device (``0``, ``"0"``, ``"/dev/video0"``), a video file, or a recording (a myolearn
        session folder, a rosbag2 bag folder, a ROS 1 ``.bag``).
    topic : a recording's image topic (needed when it has several).
    speed : files and recordings play at their own rate times ``speed``; None: as fast as possible.
    loop : files and recordings start again at their end (frame numbers keep counting).
    keep_pace : skip frames over a frame period late (undecoded, counted), as a live camera drops them.
    classifier : a calibrated ``ColourClassifier``, a calibration mapping or JSON file; None: fitted in the
        camera process on ``SceneRenderer`` frames (:func:`fit_rendered` with ``calibration_seed``).
    jpeg_quality : 1-100. classify_width : frames wider (pixels) are downscaled to it to be classified.
    fps, width, height : a device's requested mode (``fps`` also for a file that does not say its rate).
    priority : nice increment 0-19 (10: below the loop, yet not starved on busy cores as SCHED_IDLE
        would leave the camera stale) or ``"idle"`` (SCHED_IDLE). cpus : the CPUs it may use (Linux).
    start_timeout : seconds to wait for the first frame (OpenCV's import, the source opened).

    Notes
    -----
    A source that cannot be opened raises here, naming it (FileNotFoundError for a missing path,
    :class:`CameraError` otherwise). Use as a context manager, or call :meth:`close`.
    """

    def __init__(
        self,
        source: int | str | os.PathLike,
        *,
        topic: str | None = None,
        speed: float | None = 1.0,
        loop: bool = False,
        keep_pace: bool = True,
        classifier: Any = None,
        calibration_seed: int = 101,
        jpeg_quality: int = 90,
        classify_width: int | None = 160,
        fps: float | None = None,
        width: int | None = None,
        height: int | None = None,
        priority: str | int = 10,
        cpus: list[int] | None = None,
        start_timeout: float = 60.0,
    ) -> None:
        self.kind, opened, self.name = _kind(source)
        if speed is not None and not (isinstance(speed, (int, float)) and 0 < speed < math.inf):
            raise ValueError(f"speed must be a positive number or None (as fast as possible), got {speed!r}")
        if not (isinstance(jpeg_quality, int) and 1 <= jpeg_quality <= 100):
            raise ValueError(f"jpeg_quality must be an int in 1-100, got {jpeg_quality!r}")
        if classify_width is not None and not (isinstance(classify_width, int) and classify_width >= 8):
            raise ValueError(f"classify_width must be an int >= 8 or None, got {classify_width!r}")
        if not (priority == "idle" or (isinstance(priority, int) and 0 <= priority <= 19)):
            raise ValueError(f"priority must be 'idle' or a nice increment 0-19, got {priority!r}")
        if topic is not None and self.kind != "recording":
            raise ValueError(f"topic is for recordings; {self.name} is a {self.kind}")
        calib = (
            None
            if classifier is None
            else calibration_of(classifier)
            if hasattr(classifier, "fit")
            else load_config(ColourCalibration, classifier).to_json()
        )
        self.settings = {
            "speed": speed,
            "loop": bool(loop),
            "keep_pace": bool(keep_pace),
            "jpeg_quality": jpeg_quality,
            "classify_width": classify_width,
        }
        self._shm = shm_path("myolearn-camera")
        self._fd = os.open(self._shm, os.O_CREAT | os.O_EXCL | os.O_RDWR, 0o600)
        self._mm: mmap.mmap | None = None
        self._seq, self._last, self._jpeg = -1, (-1, math.nan, 0, 0.0), None
        self.torn = 0  #: reads that found the header mid-update 4 times and returned the last consistent value
        self.info: dict[str, Any] = {}  #: what the process reported at start (fps, frames, size, calibration)
        self.final: dict[str, Any] | None = None  #: its counters at a file's end
        self.ended = False  #: a non-looping file or recording has ended (normally)
        self.exit_code: int | None = None
        self._error = self._dead = None
        self._closing = False
        self._ready, self._exited = threading.Event(), threading.Event()
        rx, self._tx = os.pipe()
        self._back, back_tx = os.pipe()
        spec = dict(
            self.settings,
            kind=self.kind,
            source=opened,
            name=self.name,
            topic=topic,
            calibration=calib,
            seed=int(calibration_seed),
            fps=fps,
            width=width,
            height=height,
            priority=priority,
            cpus=None if cpus is None else sorted(int(c) for c in cpus),
            shm=str(self._shm),
            rx=rx,
            back=back_tx,
        )
        try:  # (heap: frame-sized buffers kept on the heap, not mapped afresh for each frame)
            self._proc = spawn(
                "myolearn.io._camera_worker:_camera_main",
                json.dumps(spec),
                name="myolearn-camera",
                heap=True,
                pass_fds=(rx, back_tx),
            )
        except BaseException:
            for f in (self._tx, self._back, self._fd):
                os.close(f)
            self._shm.unlink(missing_ok=True)
            raise
        finally:
            os.close(rx)
            os.close(back_tx)
        self._thread = threading.Thread(target=self._watch, name="myolearn-camera-watch", daemon=True)
        self._thread.start()
        try:
            if not self._ready.wait(start_timeout):
                raise CameraError(f"the camera process for {self.name} did not start within {start_timeout:g} s")
            if not self.info:
                raise CameraError(
                    self._error
                    or f"the camera process for {self.name} ended before its first frame (exit code {self.exit_code})"
                )
            self._mm = mmap.mmap(
                self._fd, self.info["shm_bytes"], flags=mmap.MAP_SHARED | getattr(mmap, "MAP_POPULATE", 0)
            )
        except BaseException:
            self.close()
            raise
        finally:
            self._shm.unlink(missing_ok=True)  # both ends have it open: nothing is left behind

    def _watch(self) -> None:
        """The report pipe's reader (a thread, asleep in read() but for R, E, D and the process's end)."""
        frames = Frames(f"the camera process of {self.name}'s reports")
        while chunk := _read(self._back):
            try:
                got = frames.feed(chunk)
            except FrameError as e:  # a corrupt report pipe: the process is stopped, and said dead
                self._error = str(e)
                self._proc.kill()
                break
            for tag, body in got:
                if tag == b"R":
                    self.info = json.loads(body)
                    self._ready.set()
                elif tag == b"E":
                    self._error = body.decode(errors="replace")
                elif tag == b"D":
                    self.final, self.ended = json.loads(body), True
        self.exit_code = self._proc.wait()
        if not self.ended and not self._closing:
            self._dead = (
                f"the camera process of {self.name} (pid {self._proc.pid}) ended "
                f"(exit code {self.exit_code}){': ' + self._error if self._error else ''}"
            )
        self._exited.set()
        self._ready.set()

    @property
    def pid(self) -> int:
        return self._proc.pid

    @property
    def error(self) -> str | None:
        """Why the process died mid-run (None while it runs, and after a file's normal end)."""
        return self._dead

    def alive(self) -> bool:
        """Whether the process still runs (no system call; False after a file's end, a death or close)."""
        return not self._exited.is_set()

    def wait_exit(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s for the process to end; whether it has."""
        return self._exited.wait(timeout)

    def _mapped(self) -> mmap.mmap:
        if self._dead is not None:
            raise CameraError(self._dead)
        if self._mm is None:
            raise CameraError(f"the camera of {self.name} is closed")
        return self._mm

    def latest(self) -> tuple[int, float, int, float]:
        """(frame number, decode time s, class label, confidence) of the newest frame: O(1), no system call.

        Before the first frame ``(-1, nan, 0, 0.0)``. A torn read is retried up to 4 times, then the last
        consistent value is returned. Raises :class:`CameraError` once the process has died (a file's
        normal end keeps its last frame).
        """
        mm = self._mm if self._dead is None else None
        if mm is None:
            mm = self._mapped()
        for _ in range(4):
            s = _SEQ.unpack_from(mm, 0)[0]
            if s == self._seq:
                return self._last
            if not s & 1:
                f = _FAST.unpack_from(mm, 8)
                if _SEQ.unpack_from(mm, 0)[0] == s:
                    self._seq, self._last = s, (f[0], f[1], f[3], f[4])
                    return self._last
        self.torn += 1
        return self._last

    def _consistent(self, read) -> Any:
        mm = self._mapped()
        for _ in range(4):
            s = _SEQ.unpack_from(mm, 0)[0]
            if not s & 1:
                got = read(mm, _HEAD.unpack_from(mm, 8))
                if _SEQ.unpack_from(mm, 0)[0] == s:
                    return got
        self.torn += 1
        return None

    def jpeg_frame(self) -> tuple[int, float, bytes] | None:
        """(frame number, decode time s, a copy of its JPEG) of the newest frame; None before the first (or
        while the newest JPEG did not fit its slot: counted in ``oversize``).

        Copied under the seqlock (retried; after 4 torn copies, the last consistent one)."""
        slot = self.info.get("slot_bytes", 0)

        def read(mm: mmap.mmap, h: tuple) -> tuple[int, float, bytes] | bool:
            o = _HEADER_BYTES + h[6] * slot
            return h[0] >= 0 and h[5] > 0 and (h[0], h[1], mm[o : o + h[5]])  # False: no frame, or too large

        got = self._consistent(read)
        if got is not None:
            self._jpeg = got or None
        return self._jpeg

    def jpeg(self) -> bytes | None:
        """A copy of the newest frame's JPEG (for the recorder); None before the first frame."""
        got = self.jpeg_frame()
        return None if got is None else got[2]

    def stats(self) -> dict[str, Any]:
        """Frames published and skipped, JPEGs too large for their slot, the process's CPU s since its first frame."""
        h = None if self._mm is None or self._dead else self._consistent(lambda mm, h: h)
        if h is None:
            return dict(self.final or {}, torn=self.torn)
        return {
            "frame_no": h[0],
            "published": h[10],
            "skipped": h[11],
            "oversize": h[12],
            "cpu_s": h[13],
            "cpu_per_frame_s": h[13] / h[10] if h[10] else None,
            "torn": self.torn,
        }

    def describe(self) -> dict[str, Any]:
        """JSON facts: the source, its rate and size, the settings, the classifier's calibration, counters."""
        i = self.info
        return {
            "source": self.kind,
            "name": self.name,
            "topic": i.get("topic"),
            "fps": i.get("fps"),
            "frames": i.get("frames"),
            "width": i.get("width"),
            "height": i.get("height"),
            **self.settings,
            "calibration": i.get("calibration"),
            "pid": self.pid,
            **self.stats(),
        }

    def close(self, timeout: float = 10.0) -> None:
        """Stop the process (its pipe closed; killed after ``timeout`` s) and release the memory (idempotent)."""
        if self._closing:
            return
        self._closing = True
        os.close(self._tx)
        if not self._exited.wait(timeout):
            self._proc.kill()
            self._exited.wait(timeout)
        self._thread.join(timeout)
        os.close(self._back)
        os.close(self._fd)
        if self._mm is not None:
            self._mm.close()
            self._mm = None
        self._shm.unlink(missing_ok=True)

    def __enter__(self) -> CameraProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _read(fd: int) -> bytes:
    try:
        return os.read(fd, 1 << 16)
    except OSError:
        return b""


# ------------------------------------------------------------------------------------ the session's part
