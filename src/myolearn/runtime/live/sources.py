"""Sources of a live session: precomputed sessions, recordings played back, Lab Streaming Layer, a camera.

(A paper's own simulated subject is its own source: the 2013 user is
:class:`myolearn.papers.pilarski2013.live.Subject2013Source`.)

=====================  ====================================================  =====================
source                 what it reads                                         time
=====================  ====================================================  =====================
:class:`ArraySource`   a precomputed simulated session, one row per step     the subject's own
                       (cycled): the 2011 subject, Vasan's demonstrations     (one row per step)
:class:`PlaybackSource`  a recording, sample-and-hold in time; raw EMG       the recording's,
                       between two steps fed through an :class:`EMGPipeline`  x ``speed``
:class:`LSLSource`     a person's EMG from an LSL stream                     wall clock (live)
=====================  ====================================================  =====================

Each returns the step's values by stream name (float vectors; events as a
text or None), or None once a recording has ended.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ...io.rosbag import Track
from ...signals.pipeline import EMGPipeline
from .base import ArmState, Source, StreamSpec

__all__ = ["ArraySource", "PlaybackSource", "LSLSource", "CameraSource", "MergedSource"]


class ArraySource(Source):
    """Precomputed per-step values played one row per step, cycled (a simulated session).

    Parameters
    ----------
    streams : the array streams (one per key of ``arrays``).
    arrays : stream name -> (T, channels) values, row k for step k.
    rate : the rows' rate (Hz): the session's rate.
    activity : optional (T,) index of the cued activity per row, with ``activities`` naming them: an
        ``"activity"`` event stream (the name when it changes) and :meth:`cue`.
    cycle : start again at row 0 after the last (else the source ends).
    info : facts for :meth:`describe` (the simulated subject, its seed).
    """

    def __init__(
        self,
        streams: Sequence[StreamSpec],
        arrays: Mapping[str, np.ndarray],
        rate: float,
        *,
        activity: np.ndarray | None = None,
        activities: Sequence[str] = (),
        cycle: bool = True,
        info: Mapping[str, Any] | None = None,
    ) -> None:
        self.arrays = {k: np.ascontiguousarray(v, dtype=np.float64) for k, v in arrays.items()}
        lengths = {len(v) for v in self.arrays.values()}
        if len(lengths) != 1 or 0 in lengths:
            raise ValueError(f"every array needs the same, non-zero number of rows, got {sorted(lengths)}")
        self.T = lengths.pop()
        specs = list(streams)
        for s in specs:
            if s.name not in self.arrays or self.arrays[s.name].shape[1:] != (s.size,):
                raise ValueError(f"stream {s.name!r} needs an array of shape (T, {s.size})")
        self.activity = None if activity is None else np.asarray(activity, dtype=np.int64)
        self.activities = tuple(activities)
        if self.activity is not None:
            if self.activity.shape != (self.T,) or not self.activities:
                raise ValueError("activity needs one index per row and the activities' names")
            specs.append(StreamSpec("activity", kind="event", description="the cued activity, when it changes"))
            change = np.flatnonzero(np.diff(self.activity)) + 1
            self._changes = change
        self.streams = tuple(specs)
        self.rate, self.cycle = float(rate), bool(cycle)
        self.info = dict(info or {})
        self.k = -1
        self._last_activity = -1

    def read(self, t: float, arm: ArmState) -> dict[str, Any] | None:
        self.k += 1
        if self.k >= self.T:
            if not self.cycle:
                return None
            self.k = 0
        k = self.k
        out: dict[str, Any] = {name: a[k] for name, a in self.arrays.items()}
        if self.activity is not None:
            a = int(self.activity[k])
            out["activity"] = self.activities[a] if a != self._last_activity else None
            self._last_activity = a
        return out

    def cue(self, t: float) -> dict[str, Any] | None:
        """The activity of the current row, the next one and when it comes (session time, s)."""
        if self.activity is None or self.k < 0:
            return None
        k = self.k
        later = self._changes[self._changes > k]
        if len(later):
            nxt = int(later[0])
        elif self.cycle and len(self._changes):
            nxt = self.T + int(self._changes[0]) if self.activity[0] != self.activity[-1] else self.T
        else:
            return {"now": self.activities[self.activity[k]], "next": None, "next_at": None}
        return {
            "now": self.activities[self.activity[k]],
            "next": self.activities[self.activity[nxt % self.T]],
            "next_at": t + (nxt - k) / self.rate,
        }

    def describe(self) -> dict[str, Any]:
        return {"type": type(self).__name__, "rows": self.T, "rate_hz": self.rate, "cycle": self.cycle, **self.info}


class PlaybackSource(Source):
    """A recording played back at the session's rate (see the module docstring).

    ``tracks`` maps each stream name to its :class:`Track`; at session time
    ``t`` an array stream gives its last value stamped at or before
    ``start + t`` (sample-and-hold), an event stream the texts stamped since
    the last step, an image stream the newest frame since the last step.
    ``raw_emg``, if given, is a track of raw samples whose rows stamped since
    the last step are fed through ``pipeline`` to give the ``emg`` stream.
    The source ends after its last stamp (None), or starts again with ``loop``.
    """

    def __init__(
        self,
        tracks: Mapping[str, Track],
        specs: Mapping[str, StreamSpec] | None = None,
        *,
        loop: bool = False,
        raw_emg: Track | None = None,
        pipeline: EMGPipeline | None = None,
        emg_labels: Sequence[str] | None = None,
        info: Mapping[str, Any] | None = None,
    ) -> None:
        if not tracks and raw_emg is None:
            raise ValueError("the recording has none of the streams asked for")
        self.tracks = dict(tracks)
        specs = dict(specs or {})
        streams = []
        for name, tr in self.tracks.items():
            if name in specs:
                streams.append(specs[name])
            elif tr.kind == "event":
                streams.append(StreamSpec(name, kind="event"))
            else:
                labels = tr.labels or [f"{name}{i}" for i in range(np.asarray(tr.values).shape[1])]
                streams.append(StreamSpec(name, tuple(labels), "a.u."))
        if raw_emg is not None:
            if pipeline is None:
                raise ValueError("raw EMG needs an EMGPipeline")
            labels = emg_labels or [f"s{i + 1}" for i in range(len(pipeline.pairs))]
            streams.append(StreamSpec("emg", tuple(labels), "a.u.", description="EMG features of the raw recording"))
            streams.append(
                StreamSpec(
                    "channels",
                    tuple(f"ch{i + 1}" for i in range(pipeline.n_channels)),
                    "a.u.",
                    description="smoothed raw channels",
                )
            )
        self.streams = tuple(streams)
        self.raw, self.pipeline = raw_emg, pipeline
        stamps = [tr.ns for tr in self.tracks.values() if len(tr.ns)] + ([raw_emg.ns] if raw_emg is not None else [])
        if not stamps or not any(len(s) for s in stamps):
            raise ValueError("the recording holds no messages of the streams asked for")
        self.first_ns = int(min(s[0] for s in stamps if len(s)))
        self.last_ns = int(max(s[-1] for s in stamps if len(s)))
        self.loop = bool(loop)
        self.info = dict(info or {})
        self._pos = {name: -1 for name in self.tracks}
        self._raw_pos = 0
        self._offset = 0  # ns added by looping
        self.laps = 0

    def _reset(self) -> None:
        self._pos = {name: -1 for name in self.tracks}
        self._raw_pos = 0

    def read(self, t: float, arm: ArmState) -> dict[str, Any] | None:
        now = self.first_ns + int(round(t * 1e9)) - self._offset
        if now > self.last_ns:
            if not self.loop:
                return None
            self._offset += self.last_ns - self.first_ns + 1
            self.laps += 1
            self._reset()
            now = self.first_ns + int(round(t * 1e9)) - self._offset
        out: dict[str, Any] = {}
        for name, tr in self.tracks.items():
            i = self._pos[name]
            j = i
            n = len(tr.ns)
            while j + 1 < n and tr.ns[j + 1] <= now:
                j += 1
            self._pos[name] = j
            if tr.kind == "event":
                texts = [str(tr.values[q]) for q in range(i + 1, j + 1)]
                out[name] = "; ".join(texts) if texts else None
            elif tr.kind == "image":  # the newest frame stamped since the last step, else none
                out[name] = tr.values[j] if j > i else None
            else:
                out[name] = tr.values[j] if j >= 0 else np.zeros(np.asarray(tr.values).shape[1])
        if self.raw is not None:
            i = self._raw_pos
            j = int(np.searchsorted(self.raw.ns, now, side="right"))
            feats = self.pipeline(self.raw.values[i:j])
            self._raw_pos = j
            out["emg"], out["channels"] = feats, self.pipeline.channels
        return out

    def describe(self) -> dict[str, Any]:
        return {
            "type": type(self).__name__,
            "streams": sorted(self.tracks),
            "span_s": (self.last_ns - self.first_ns) / 1e9,
            "loop": self.loop,
            **self.info,
        }


class LSLSource(Source):
    """A person's EMG from a Lab Streaming Layer stream, through an :class:`EMGPipeline`.

    Every read pulls whatever arrived (never waiting) and feeds it to the
    pipeline (``tau`` per sample, or ``time_constant`` in s at the stream's
    rate); :attr:`fresh` says whether anything did (the session's stall
    watchdog). Non-finite samples are held at the channel's last value and
    counted by the inlet (:attr:`bad_samples`).
    """

    live = True

    def __init__(
        self,
        name: str | None = None,
        type: str | None = None,
        *,
        timeout: float = 5.0,
        pairs: Sequence[tuple[int, int]] = ((0, 1), (2, 3)),
        tau: float = 0.05,
        time_constant: float | None = None,
        scale: Sequence[float] | None = None,
        prefilter: bool = False,
        mains: float = 60.0,
        labels: Sequence[str] | None = None,
    ) -> None:
        from ...io.lsl import LSLInput

        self.inlet = LSLInput(name=name, type=type, timeout=timeout)
        rate = self.inlet.rate if self.inlet.rate > 0 else 200.0  # an irregular stream: the Myo's rate
        if time_constant is not None:  # the smoothing's time constant at the stream's own rate
            tau = 1.0 - float(np.exp(-1.0 / (rate * time_constant)))
        self.pipeline = EMGPipeline(self.inlet.n_channels, rate, pairs, tau, scale, prefilter, mains)
        labels = tuple(labels or (f"s{i + 1}" for i in range(len(self.pipeline.pairs))))
        self.streams = (
            StreamSpec("emg", labels, "a.u.", description="EMG features (differential pairs)"),
            StreamSpec("channels", tuple(self.inlet.labels), "a.u.", description="smoothed channels"),
        )
        self.fresh = False

    def read(self, t: float, arm: ArmState) -> dict[str, Any]:
        x, _ = self.inlet.pull(timeout=0.0)
        self.fresh = len(x) > 0
        feats = self.pipeline(x)
        return {"emg": feats, "channels": self.pipeline.channels}

    @property
    def bad_samples(self) -> int:
        return self.inlet.bad_samples

    def close(self) -> None:
        try:
            self.inlet.close()
        except Exception:  # noqa: BLE001 - the stream may be gone already
            pass

    def describe(self) -> dict[str, Any]:
        return {
            "type": type(self).__name__,
            "stream": self.inlet.name,
            "stream_type": self.inlet.type,
            "source_id": self.inlet.source_id,
            "rate_hz": self.inlet.rate,
            "pipeline": self.pipeline.describe(),
        }


class CameraSource(Source):
    """The camera as a session's source: stream ``class`` (label, confidence), held between frames.

    ``camera``: a running :class:`~myolearn.io.camera.CameraProcess` (closed with the source unless
    ``own`` is False), or its arguments as keywords. With ``record_frames`` a second stream ``frame``
    (kind image) carries the newest frame's JPEG bytes (for ``sensor_msgs/CompressedImage``), only in
    the steps where a new frame arrived; :attr:`fresh` says whether one did. After the last frame of
    a non-looping file or recording, :meth:`read` returns None. A camera process that died raises
    :class:`~myolearn.io.camera.CameraError`.
    """

    live = True

    def __init__(
        self,
        camera: Any = None,
        *,
        record_frames: bool = False,
        own: bool = True,
        lazy: bool = False,
        **camera_args: Any,
    ) -> None:
        if (camera is None) == (not camera_args):
            raise ValueError("give a CameraProcess or the arguments of one (source=...), not both")
        from ...io.camera import CameraProcess

        self._args = camera_args
        # lazy: the camera process starts with the session's clock (start()), so a file plays from its start
        self.camera = None if lazy else CameraProcess(**camera_args) if camera is None else camera
        self.own, self.record_frames = own or camera is None, bool(record_frames)
        cls = StreamSpec(
            "class",
            ("label", "confidence"),
            ("class", "1"),
            "array",
            "object seen by the camera (0 none, 1 blue ball, 2 red sponge, 3 yellow ball) and the "
            "classifier's confidence in [0, 1], held between frames",
        )
        frame = StreamSpec(
            "frame",
            kind="image",
            description="the newest camera frame as JPEG bytes, only in steps where a new frame arrived",
        )
        self.streams = (cls, frame) if record_frames else (cls,)
        self.fresh, self._no, self._value = False, -1, np.array([0.0, 0.0])

    def start(self) -> None:
        if self.camera is None:
            from ...io.camera import CameraProcess

            self.camera = CameraProcess(**self._args)

    def read(self, t: float, arm: ArmState | None = None) -> dict[str, Any] | None:
        """``{"class": [label, confidence]}`` (and ``"frame"``: JPEG bytes when fresh), or None at the end."""
        ended = self.camera.ended  # read first: once it is set, latest() already sees the last frame
        no, _, label, conf = self.camera.latest()
        self.fresh = no != self._no
        if not self.fresh and ended:
            return None
        if self.fresh:
            self._no, self._value = no, np.array([float(label), conf])  # a new array: hooks may keep the old
        values: dict[str, Any] = {"class": self._value}
        if self.fresh and self.record_frames and (jpeg := self.camera.jpeg()) is not None:
            values["frame"] = jpeg
        return values

    def describe(self) -> dict[str, Any]:
        cam = self.camera.describe() if self.camera is not None else {k: str(v) for k, v in self._args.items()}
        return {"type": type(self).__name__, "record_frames": self.record_frames, **cam}

    def close(self) -> None:
        if self.own and self.camera is not None:
            self.camera.close()


class MergedSource(Source):
    """Several sources read as one (an EMG source and a camera): their streams side by side.

    Stream names must not clash. The first source is the primary one: the
    merged source is live and fresh as it is (its silence is what the stall
    watchdog watches; a camera fails by its own error instead), ends when
    any part ends, and gives the primary's ``cue`` and ``pipeline``.
    """

    def __init__(self, sources: Sequence[Source]) -> None:
        self.sources = list(sources)
        names: dict[str, int] = {}
        for i, s in enumerate(self.sources):
            for spec in s.streams:
                if spec.name in names:
                    raise ValueError(f"two sources give a stream {spec.name!r}")
                names[spec.name] = i
        self.streams = tuple(spec for s in self.sources for spec in s.streams)
        self.live = self.sources[0].live
        self.pipeline = getattr(self.sources[0], "pipeline", None)
        self.fresh = True

    def __enter__(self):
        for s in self.sources:
            s.__enter__()
        return self

    def start(self) -> None:
        for s in self.sources:
            s.start()

    def close(self) -> None:
        for s in reversed(self.sources):
            s.close()

    def bind(self, arm_joints: Sequence[str], streams: Mapping[str, StreamSpec]) -> None:
        for s in self.sources:
            s.bind(arm_joints, streams)

    def read(self, t: float, arm: ArmState) -> dict[str, Any] | None:
        out: dict[str, Any] = {}
        for s in self.sources:
            v = s.read(t, arm)
            if v is None:
                return None
            out.update(v)
        self.fresh = self.sources[0].fresh
        return out

    def cue(self, t: float) -> dict[str, Any] | None:
        f = getattr(self.sources[0], "cue", None)
        return f(t) if f is not None else None

    def describe(self) -> dict[str, Any]:
        return {"type": type(self).__name__, "sources": [s.describe() for s in self.sources]}
