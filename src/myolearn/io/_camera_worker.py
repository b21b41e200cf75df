"""The camera process of :mod:`myolearn.io.camera`: read, classify, encode, publish (and the calibration JSON).

Everything here runs in the camera process except the calibration functions, which
:mod:`myolearn.io.camera` re-exports. The shared memory it publishes into::

    0    seq (uint64): odd while the header is being written
    8    frame_no, t decoded, t published, label, confidence, JPEG length, slot, position (s),
         width, height, published, skipped, oversize, CPU s since the first frame (_HEAD)
    128  two JPEG slots of ``slot_bytes`` each; the header's slot holds its frame's JPEG

Reports to the parent on its pipe, each a frame (:mod:`myolearn.processes.framing`: a tag byte, a
4-byte length) of a JSON or text body:
``R`` (ready: the source's facts), ``E`` (an error, then the process exits 1), ``D`` (a file's
or recording's end, with the counters). The parent's end of the other pipe closing (it closed the
camera, or died) ends the process.
"""

from __future__ import annotations

import json
import math
import mmap
import os
import select
import signal
import struct
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field, model_validator

from ..config import ConfigModel, load_config
from ..processes import lower_priority, run_on, send_frame

__all__ = [
    "CameraError",
    "ColourCalibration",
    "calibration_of",
    "classifier_from",
    "save_calibration",
    "load_calibration",
    "fit_rendered",
]

_SEQ = struct.Struct("<Q")  # the seqlock's counter, at 0
_HEAD = struct.Struct("<qddqdqqdqqqqqd")  # the header's fields, at 8 (see above)
_FAST = struct.Struct("<qddqd")  # its first five fields: what latest() reads
_HEADER_BYTES = 128


class CameraError(RuntimeError):
    """A camera source that cannot be opened, decoded or read, or a camera process that died."""


# ---------------------------------------------------------------------------------------- calibration
class ColourCalibration(ConfigModel):
    """A ``ColourClassifier``'s calibration as JSON: its thresholds and each class's hue bins."""

    format: Literal["myolearn-colour-classifier"] = "myolearn-colour-classifier"
    version: Literal[1] = 1
    n_bins: int = Field(36, ge=2, le=360)
    min_saturation: float = Field(0.45, ge=0, le=1)
    min_value: float = Field(0.2, ge=0, le=1)
    min_fraction: float = Field(0.004, gt=0, lt=1)
    bins: dict[str, list[int]] = Field(min_length=1)  # class label (>= 1, as text) -> its hue bins

    @model_validator(mode="after")
    def _check_bins(self) -> ColourCalibration:
        for key, b in self.bins.items():
            if not key.isdigit() or int(key) < 1:
                raise ValueError(f"bins: class {key!r} must be a positive integer label")
            if not b or len(set(b)) != len(b) or min(b) < 0 or max(b) >= self.n_bins:
                raise ValueError(f"bins[{key!r}]: must be distinct hue bins in 0-{self.n_bins - 1}, got {b}")
        return self


def calibration_of(clf: Any) -> dict[str, Any]:
    """A calibrated ``ColourClassifier``'s calibration as a (validated) JSON object."""
    if not getattr(clf, "bins", None):
        raise ValueError("the classifier is not calibrated (no hue bins): call fit() first")
    d = {
        "n_bins": clf.n_bins,
        "min_saturation": clf.min_saturation,
        "min_value": clf.min_value,
        "min_fraction": clf.min_fraction,
        "bins": {str(int(c)): [int(v) for v in b] for c, b in clf.bins.items()},
    }
    return load_config(ColourCalibration, d).to_json()


def classifier_from(calibration: Mapping[str, Any] | ColourCalibration | str | os.PathLike) -> Any:
    """A ``ColourClassifier`` from a calibration: a mapping, a model, or a JSON file (errors name the key)."""
    from ..signals.vision import ColourClassifier

    c = load_config(ColourCalibration, calibration)
    clf = ColourClassifier(c.n_bins, c.min_saturation, c.min_value, c.min_fraction)
    clf.bins = {int(k): np.array(sorted(v), dtype=np.int64) for k, v in c.bins.items()}
    return clf


def save_calibration(clf: Any, path: str | os.PathLike) -> None:
    """Write a classifier's calibration to a JSON file, atomically (temporary file, rename)."""
    p = Path(path)
    tmp = p.with_name(f".{p.name}.tmp")
    tmp.write_text(json.dumps(calibration_of(clf), indent=1))
    os.replace(tmp, p)


def load_calibration(path: str | os.PathLike) -> Any:
    """A classifier from a calibration file; a :class:`~myolearn.config.ConfigError` names the file and key."""
    return classifier_from(path)


def fit_rendered(seed: int = 101, n: int = 120, height: int = 120, width: int = 160) -> Any:
    """A classifier fitted on ``n`` ``SceneRenderer`` frames (objects 0-3 in turn), as ``vasan2017`` does
    (its first trial at seed 0 renders with seed 101)."""
    from ..signals.vision import ColourClassifier, SceneRenderer

    r = SceneRenderer(height, width, seed=seed)
    return ColourClassifier().fit([r.render(k % 4) for k in range(n)], [k % 4 for k in range(n)])


# ------------------------------------------------------------------------------- in the camera process
class _ParentGone(Exception):
    pass


class _Video:
    """A video file or a V4L2 device: ``advance()`` grabs the next frame, ``decode()`` decodes it."""

    def __init__(self, cfg: dict[str, Any]) -> None:
        import cv2

        self.cv2, self.cfg, self.name, self.device = cv2, cfg, cfg["name"], cfg["kind"] == "device"
        self.in_pass, self.count, self.buf, self.cap = 0, 0, None, self._open()
        self.fps = float(self.cap.get(cv2.CAP_PROP_FPS))
        if not self.device and not self.fps > 0:
            if cfg["fps"] is None:
                raise CameraError(f"video file {self.name}: no frame rate in the file; give fps")
            self.fps = float(cfg["fps"])
        n = int(self.cap.get(cv2.CAP_PROP_FRAME_COUNT))
        self.frames, self.paced = (None if self.device or n <= 0 else n), not self.device

    def _open(self):
        cv2, cfg = self.cv2, self.cfg
        cap = cv2.VideoCapture(cfg["source"], cv2.CAP_V4L2) if self.device else cv2.VideoCapture(cfg["source"])
        if self.device:
            for prop, key in (
                (cv2.CAP_PROP_FRAME_WIDTH, "width"),
                (cv2.CAP_PROP_FRAME_HEIGHT, "height"),
                (cv2.CAP_PROP_FPS, "fps"),
            ):
                if cfg[key] is not None:
                    cap.set(prop, cfg[key])
            cap.set(cv2.CAP_PROP_BUFFERSIZE, 1)  # the freshest frame, not a queue of old ones
        if not cap.isOpened():
            raise CameraError(f"{'camera device' if self.device else 'video file'} {self.name}: OpenCV cannot open it")
        return cap

    def advance(self) -> float | None:
        """Grab the next frame (not decoded); its time in the video (s, continuing over loops), None at the end."""
        if not self.cap.grab():
            if self.device:
                raise CameraError(f"camera device {self.name}: stopped delivering frames")
            if not self.cfg["loop"] or self.in_pass == 0:
                return None
            self.cap.release()
            self.cap, self.in_pass = self._open(), 0
            if not self.cap.grab():
                return None
        self.in_pass, self.count = self.in_pass + 1, self.count + 1
        return math.nan if self.device else (self.count - 1) / self.fps

    def decode(self) -> tuple[np.ndarray, bytes | None]:
        ok, self.buf = self.cap.retrieve(self.buf)  # decoded into the same buffer each time
        if not ok or self.buf is None:
            raise CameraError(f"{self.name}: frame {self.in_pass - 1} cannot be decoded")
        return self.buf, None


class _Bag:
    """The image topic of a recording (a session's complete segments in turn, or one bag)."""

    _TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")

    def __init__(self, cfg: dict[str, Any]) -> None:
        import cv2
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore

        self.cv2, self.cfg, self.name, self.AnyReader = cv2, cfg, cfg["name"], AnyReader
        self.store, root = get_typestore(Stores.ROS2_HUMBLE), Path(cfg["source"])
        self.paths = [root]
        if (root / "session.json").exists():  # a crash's open segment (no metadata.yaml) is skipped
            self.paths = [p for p in sorted(root.glob("segment_*")) if (p / "metadata.yaml").exists()]
        seen, found = {}, []  # image topic -> type; per bag: (topic, count) of its image connections, its span
        for p in self.paths:
            try:
                with AnyReader([p], default_typestore=self.store) as r:
                    seen.update({c.topic: c.msgtype for c in r.connections if c.msgtype in self._TYPES})
                    found.append(([(c.topic, c.msgcount) for c in r.connections], r.start_time, r.end_time))
            except Exception as e:
                raise CameraError(f"recording {p}: cannot be read ({type(e).__name__}: {e})") from e
        topic = cfg["topic"]
        if topic is None and len(seen) != 1:
            raise CameraError(f"recording {self.name}: {len(seen)} image topics {sorted(seen)}; give topic")
        self.topic = topic = topic or next(iter(seen))
        if topic not in seen:
            raise CameraError(f"recording {self.name}: no image topic {topic!r}; its image topics: {sorted(seen)}")
        mine = [(sum(n for t, n in c if t == topic), a, b) for c, a, b in found if any(t == topic for t, _ in c)]
        self.frames = sum(n for n, _, _ in mine)
        self.span = (mine[-1][2] - mine[0][1]) / 1e9 if mine else 0.0
        self.fps = (self.frames - 1) / self.span if self.frames > 1 and self.span > 0 else math.nan
        self.paced, self.offset, self.it, self.raw = True, 0.0, self._messages(), None

    def _messages(self):
        for p in self.paths:
            with self.AnyReader([p], default_typestore=self.store) as r:
                for conn, ts, raw in r.messages(connections=[c for c in r.connections if c.topic == self.topic]):
                    yield r, conn, ts, raw

    def advance(self) -> float | None:
        """Read the next message (not decoded); its recorded time (s, continuing over loops), None at the end."""
        self.raw = next(self.it, None)
        if self.raw is None and self.cfg["loop"] and self.frames:
            self.offset += self.span + (1.0 / self.fps if self.fps > 0 else 0.0)
            self.it = self._messages()
            self.raw = next(self.it, None)
        return None if self.raw is None else self.raw[2] / 1e9 + self.offset

    def decode(self) -> tuple[np.ndarray, bytes | None]:
        cv2, (r, conn, ts, raw) = self.cv2, self.raw
        where = f"recording {self.name}, topic {conn.topic}, message at {ts} ns"
        msg = r.deserialize(raw, conn.msgtype)
        data = np.asarray(msg.data, dtype=np.uint8)
        if conn.msgtype.endswith("CompressedImage"):
            bgr = cv2.imdecode(data, cv2.IMREAD_COLOR)
            if bgr is None:
                raise CameraError(f"{where}: cannot decode the compressed frame (format {msg.format!r})")
            return bgr, (data.tobytes() if data[:2].tobytes() == b"\xff\xd8" else None)  # a JPEG passes through
        ch, code = {
            "rgb8": (3, cv2.COLOR_RGB2BGR),
            "bgr8": (3, None),
            "rgba8": (4, cv2.COLOR_RGBA2BGR),
            "bgra8": (4, cv2.COLOR_BGRA2BGR),
            "mono8": (1, cv2.COLOR_GRAY2BGR),
        }.get(msg.encoding, (0, 0))
        h, w, step = int(msg.height), int(msg.width), int(msg.step)
        if not ch:
            raise CameraError(f"{where}: unsupported image encoding {msg.encoding!r}")
        if data.size < h * step or step < w * ch:
            raise CameraError(f"{where}: {data.size} bytes for a {w} x {h} {msg.encoding} frame of step {step}")
        img = data[: h * step].reshape(h, step)[:, : w * ch].reshape(h, w, ch)
        return (np.ascontiguousarray(img) if code is None else cv2.cvtColor(img, code)), None


def _camera_main(spec: str) -> None:
    """The camera process (``spec``: JSON from :class:`CameraProcess`); reports R(eady), E(rror), D(one)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when to stop
    cfg = json.loads(spec)
    lower_priority(cfg["priority"])
    run_on(cfg["cpus"])
    code = 0
    try:
        _run(cfg, cfg["rx"], cfg["back"])
    except _ParentGone:
        pass
    except BaseException as e:
        send_frame(cfg["back"], b"E", (str(e) if isinstance(e, CameraError) else f"{type(e).__name__}: {e}").encode())
        code = 1
    finally:
        Path(cfg["shm"]).unlink(missing_ok=True)
    sys.exit(code)


def _run(cfg: dict[str, Any], rx: int, back: int) -> None:
    import cv2

    src = _Bag(cfg) if cfg["kind"] == "recording" else _Video(cfg)
    clf = classifier_from(cfg["calibration"]) if cfg["calibration"] else fit_rendered(cfg["seed"])
    speed, keep_pace, cw = cfg["speed"], cfg["keep_pace"], cfg["classify_width"]
    paced = src.paced and speed is not None
    period = 1.0 / (src.fps * speed) if paced and src.fps > 0 else 0.0
    pos = src.advance()
    if pos is None:
        raise CameraError(f"{cfg['kind']} {cfg['name']}: holds no frames")
    k, (bgr, jpeg) = 0, src.decode()
    h, w = bgr.shape[:2]
    slot = (w * h * 3 + 65536 + 4095) // 4096 * 4096  # a JPEG larger than this is not handed over (counted)
    fd = os.open(cfg["shm"], os.O_RDWR)
    try:
        os.ftruncate(fd, _HEADER_BYTES + 2 * slot)
        mm = mmap.mmap(fd, _HEADER_BYTES + 2 * slot)
    finally:
        os.close(fd)
    _HEAD.pack_into(mm, 8, -1, math.nan, math.nan, 0, 0.0, 0, 0, math.nan, w, h, 0, 0, 0, 0.0)
    info = {
        "fps": src.fps if src.fps > 0 else None,
        "frames": src.frames,
        "width": w,
        "height": h,
        "calibration": calibration_of(clf),
        "shm_bytes": _HEADER_BYTES + 2 * slot,
        "slot_bytes": slot,
        "topic": getattr(src, "topic", None),
    }
    send_frame(back, b"R", json.dumps(info).encode())
    params = [cv2.IMWRITE_JPEG_QUALITY, cfg["jpeg_quality"]]
    seq, cur, published, skipped, oversize = 0, 1, 0, 0, 0
    t0, pos0, cpu0 = time.monotonic(), pos, time.process_time()  # CPU from here on: per frame, no start-up
    while True:
        t_dec = time.monotonic()
        small = (
            bgr
            if cw is None or bgr.shape[1] <= cw
            else cv2.resize(bgr, (cw, max(1, round(bgr.shape[0] * cw / bgr.shape[1]))), interpolation=cv2.INTER_AREA)
        )
        det = clf(cv2.cvtColor(small, cv2.COLOR_BGR2RGB))
        data = jpeg if jpeg is not None else cv2.imencode(".jpg", bgr, params)[1]
        n = len(data)
        if n > slot:
            n, oversize = 0, oversize + 1
        else:
            cur = 1 - cur
            mm[_HEADER_BYTES + cur * slot : _HEADER_BYTES + cur * slot + n] = data
        published += 1
        head = _HEAD.pack(
            k,
            t_dec,
            time.monotonic(),
            det.label,
            det.confidence,
            n,
            cur,
            pos,
            bgr.shape[1],
            bgr.shape[0],
            published,
            skipped,
            oversize,
            time.process_time() - cpu0,
        )
        _SEQ.pack_into(mm, 0, seq + 1)  # odd while the header is written: a copy of 112 bytes
        mm[8 : 8 + _HEAD.size] = head
        seq += 2
        _SEQ.pack_into(mm, 0, seq)
        while True:  # the next frame when it is due; with keep_pace, one over a period late is skipped undecoded
            pos = src.advance()
            if pos is None:
                stats = {
                    "published": published,
                    "skipped": skipped,
                    "oversize": oversize,
                    "cpu_s": time.process_time() - cpu0,
                }
                return send_frame(back, b"D", json.dumps(stats).encode())
            k += 1
            wait = t0 + (pos - pos0) / speed - time.monotonic() if paced else 0.0
            if select.select([rx], [], [], max(0.0, wait))[0]:
                raise _ParentGone  # the parent's end closed: it closed us, or died
            if not (keep_pace and paced and -wait > period):
                break
            skipped += 1
        bgr, jpeg = src.decode()
