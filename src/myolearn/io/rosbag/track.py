"""A recorded stream read whole, for replay by sample-and-hold: integer ns stamps (``ns``) and one array of values.

A live session that replays a recording steps at its own rate: at each step
it takes, from every track, the last sample stamped at or before the step's
time (:meth:`Track.at`), and the events stamped since the last step
(:meth:`Track.between`). Tracks come from :meth:`myolearn.io.rosbag.Playback.load`
(rosbag2 sessions and bags, ROS 1 bags), :func:`myolearn.io.xdf.xdf_tracks`
(LabRecorder's XDF) or any :class:`~myolearn.io.Recording` (:meth:`Track.from_recording`).

==================  ===========================================  ===========================================
``kind``            ``values``                                   also
==================  ===========================================  ===========================================
``"array"``         (n, channels) float64                        ``labels`` name the channels; ``units``
``"joint_state"``   (n, joints) positions, rad                   ``labels``: joint names; ``velocity``
                                                                 (n, joints) rad/s and ``effort`` (n,
                                                                 joints), or None where never recorded
                                                                 (NaN rows where one message lacks them)
``"event"``         (n,) object array of texts                   :meth:`Track.events`: ``[(ns, text)]``
``"image"``         (n,) object array: encoded bytes (a          ``formats``: "jpeg", "png" or "rgb8" per
                    CompressedImage, kept encoded: a tenth of    frame; :meth:`Track.frame` decodes to
                    the memory) or an h x w x 3 uint8 RGB        h x w x 3 uint8 RGB
                    frame (a raw Image)
==================  ===========================================  ===========================================
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .messages import decode_frame

if TYPE_CHECKING:  # pragma: no cover
    from ..recording import Recording

__all__ = ["Track", "TRACK_KINDS"]

TRACK_KINDS = ("array", "joint_state", "event", "image")


def _object_array(items: Sequence[Any]) -> np.ndarray:
    out = np.empty(len(items), dtype=object)
    for i, v in enumerate(items):
        out[i] = v
    return out


@dataclass(frozen=True, eq=False)
class Track:
    """One topic of a recording: ``ns`` (n,) int64 stamps in ns, non-decreasing, and its ``values``.

    See the module's table for ``values`` by ``kind``. ``labels`` and
    ``units`` describe the channels (either may be empty where the recording
    does not say); ``topic`` names the track (a rosbag topic, an XDF
    stream's name). Made as ``Track(ns, values, labels, kind)`` too.
    """

    ns: np.ndarray
    values: np.ndarray
    labels: tuple[str, ...] = ()
    kind: str = "array"
    topic: str = ""
    units: tuple[str, ...] = ()
    velocity: np.ndarray | None = None
    effort: np.ndarray | None = None
    formats: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in TRACK_KINDS:
            raise ValueError(f"track {self.topic!r}: kind must be one of {TRACK_KINDS}, got {self.kind!r}")
        ns = np.asarray(self.ns)
        if ns.ndim != 1 or not (ns.dtype.kind in "iu" or len(ns) == 0):
            raise ValueError(
                f"track {self.topic!r}: stamps must be a 1-d integer array of ns, got {ns.dtype} {ns.shape}"
            )
        ns = ns.astype(np.int64)
        if len(ns) > 1 and not (np.diff(ns) >= 0).all():
            raise ValueError(f"track {self.topic!r}: stamps must not decrease")
        n = len(ns)
        object.__setattr__(self, "ns", ns)
        object.__setattr__(self, "labels", tuple(self.labels or ()))
        object.__setattr__(self, "units", tuple(self.units or ()))
        object.__setattr__(self, "formats", tuple(self.formats or ()))
        if self.kind in ("array", "joint_state"):
            values = np.asarray(self.values, dtype=np.float64)
            if values.ndim != 2 or len(values) != n:
                raise ValueError(f"track {self.topic!r}: values must be ({n}, channels), got {values.shape}")
            if self.labels and len(self.labels) != values.shape[1]:
                raise ValueError(f"track {self.topic!r}: {len(self.labels)} labels for {values.shape[1]} channels")
            if self.units and len(self.units) != values.shape[1]:
                raise ValueError(f"track {self.topic!r}: {len(self.units)} units for {values.shape[1]} channels")
            for name in ("velocity", "effort"):
                v = getattr(self, name)
                if v is not None:
                    v = np.asarray(v, dtype=np.float64)
                    if v.shape != values.shape:
                        raise ValueError(f"track {self.topic!r}: {name} has shape {v.shape}, positions {values.shape}")
                    object.__setattr__(self, name, v)
        else:
            values = (
                self.values
                if isinstance(self.values, np.ndarray) and self.values.dtype == object
                else _object_array(list(self.values))
            )
            if values.shape != (n,):
                raise ValueError(f"track {self.topic!r}: {len(values)} values for {n} stamps")
            if self.kind == "image" and len(self.formats) != n:
                raise ValueError(f"track {self.topic!r}: {len(self.formats)} formats for {n} frames")
        object.__setattr__(self, "values", values)

    def __len__(self) -> int:
        return len(self.ns)

    def __repr__(self) -> str:
        return f"Track({self.topic!r}, {self.kind}, {len(self)} samples over {self.span_ns / 1e9:g} s)"

    @property
    def span_ns(self) -> int:
        """Time from the first stamp to the last (ns; 0 with fewer than two)."""
        return int(self.ns[-1] - self.ns[0]) if len(self.ns) > 1 else 0

    def index_at(self, ns):
        """Index of the last sample stamped at or before ``ns`` (-1 before the first); arrays of ns too."""
        i = np.searchsorted(self.ns, ns, side="right") - 1
        return int(i) if np.ndim(i) == 0 else i

    def at(self, ns: int) -> Any:
        """The value held at ``ns``: the last sample at or before it (None before the first).

        A row of channel values (array), the joint positions (joint_state),
        the text (event) or the decoded RGB frame (image).
        """
        i = self.index_at(ns)
        if i < 0:
            return None
        return self.frame(i) if self.kind == "image" else self.values[i]

    def between(self, after_ns: int, upto_ns: int) -> slice:
        """The samples stamped in ``(after_ns, upto_ns]``: those a step at ``upto_ns`` sees first."""
        return slice(
            int(np.searchsorted(self.ns, after_ns, side="right")), int(np.searchsorted(self.ns, upto_ns, side="right"))
        )

    def events(self) -> list[tuple[int, str]]:
        """An event track as ``[(ns, text), ...]``."""
        if self.kind != "event":
            raise ValueError(f"track {self.topic!r} is a {self.kind} track, not an event track")
        return [(int(s), str(v)) for s, v in zip(self.ns, self.values, strict=True)]

    def frame(self, i: int) -> np.ndarray:
        """Frame ``i`` of an image track as height x width x 3 uint8 RGB (decoded if encoded)."""
        if self.kind != "image":
            raise ValueError(f"track {self.topic!r} is a {self.kind} track, not an image track")
        v = self.values[i]
        return v if isinstance(v, np.ndarray) else decode_frame(v)

    @classmethod
    def from_recording(cls, topic: str, recording: Recording, origin_ns: int = 0) -> Track:
        """A :class:`~myolearn.io.Recording` as a track: its times (s) + ``origin_ns`` as stamps.

        Channels become an array track (labels and units from the
        recording); a recording without channels whose ``extras`` hold
        ``"events"`` (texts) becomes an event track.
        """
        ns = origin_ns + np.round(np.asarray(recording.times, dtype=np.float64) * 1e9).astype(np.int64)
        if recording.data.shape[1] == 0 and "events" in recording.extras:
            return cls(ns, _object_array([str(v) for v in recording.extras["events"]]), kind="event", topic=topic)
        return cls(ns, recording.data, tuple(recording.channels), "array", topic, tuple(recording.units))
