"""Vasan and Pilarski's workflow in rosbag2: demonstrations recorded as a live session would, then played back.

The paper recorded its ROS topics and learned from them; here the
simulated demonstrator's session is written on the topics a live session
records (:data:`ARM_TOPIC`, :data:`DEMO_STREAMS`) and read back.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ...runtime.live.base import StreamSpec
from .demonstrator import DEMO_JOINTS, OBJECT_NAMES

__all__ = ["ARM_TOPIC", "DEMO_STREAMS", "record_demonstrations", "play_demonstrations"]

#: the demonstrator's streams (:class:`DemonstrationSource`'s), by the topic a live session records each on
DEMO_STREAMS = {
    "/source/emg": StreamSpec("emg", ("emg_diff",), "a.u.", description="biceps - triceps MAV"),
    "/source/demonstration": StreamSpec(
        "demonstration", DEMO_JOINTS, ("rad", "rad", "open fraction"), description="the training arm's angles"
    ),
    "/source/class": StreamSpec(
        "class", ("label", "confidence"), ("class", "1"), description="the object seen by the camera (0 none, 1-3)"
    ),
    "/source/activity": StreamSpec("activity", kind="event", description="the object demonstrated, when it changes"),
}

#: the elbow's topic: a live session's arm joint states (the elbow's angle in rad, its velocity in rad/s)
ARM_TOPIC = "/arm/joint_states"
_ARM_SPEC = StreamSpec("joint_states", ("elbow",), "rad", "joint_state", description="the elbow (rad, rad/s)")
_OBJECT_OF = {name: k for k, name in OBJECT_NAMES.items()}


def record_demonstrations(
    d: Mapping[str, np.ndarray],
    folder: str | os.PathLike,
    rate: float,
    camera_fps: float,
    metadata: Mapping[str, Any] | None = None,
) -> Path:
    """Record a demonstration (the arrays of :func:`myolearn.papers.vasan2017.replication.demonstrations`) to a rosbag2
    session folder: :class:`~myolearn.io.rosbag.Recorder` (MCAP segments of 1 s, the inline writer), on the
    topics a live session records (:data:`ARM_TOPIC`, :data:`DEMO_STREAMS`), as the paper recorded its ROS
    topics with rosbags.

    Step ``k`` is stamped ``k / rate`` s. Each step: the elbow's joint state (``elbow`` rad, ``d_elbow``
    rad/s), the EMG difference, the training arm's angles. Each camera frame (every ``round(rate /
    camera_fps)`` steps, from step 0, as :func:`camera_classes` classified them): the class and its
    confidence, once. Each change of object: its name, an event. A class that changes between two frames
    (``camera_fps`` not the demonstration's) is a ValueError naming the step. Returns ``folder``.
    """
    from ...io.rosbag import Recorder

    T = len(d["elbow"])
    every = max(1, int(round(rate / camera_fps)))
    held = np.arange(T) - np.arange(T) % every  # the frame each step's class comes from
    for key in ("class", "class_confidence"):
        bad = np.flatnonzero(d[key] != d[key][held])
        if len(bad):
            raise ValueError(
                f"the demonstration's {key} changes at step {bad[0]}, between camera frames "
                f"(one every {every} steps at {camera_fps:g} fps and {rate:g} Hz)"
            )
    specs = {ARM_TOPIC: _ARM_SPEC, **DEMO_STREAMS}
    meta = {
        "experiment": "vasan2017",
        "rate_hz": float(rate),
        "camera_fps": float(camera_fps),
        "steps": T,
        **(metadata or {}),
        "streams": {t: spec.describe() for t, spec in specs.items()},
    }
    targets = np.stack([d[j] for j in DEMO_JOINTS], axis=1)
    classes = np.stack([d["class"], d["class_confidence"]], axis=1).astype(np.float64)
    with Recorder(folder, meta, writer="inline") as rec:
        for topic, spec in specs.items():
            rec.add_stream(topic, spec.kind, labels=spec.labels if spec.kind == "array" else None)
        last = -1
        for k in range(T):
            t = k / rate
            rec.joint_state(ARM_TOPIC, t, ("elbow",), d["elbow"][k : k + 1], d["d_elbow"][k : k + 1])
            rec.array("/source/emg", t, d["emg_diff"][k : k + 1])
            rec.array("/source/demonstration", t, targets[k])
            if k % every == 0:
                rec.array("/source/class", t, classes[k])
            obj = int(d["object"][k])
            if obj != last:
                rec.event("/source/activity", t, OBJECT_NAMES[obj])
                last = obj
    return Path(folder)


def play_demonstrations(folder: str | os.PathLike, rate: float | None = None) -> dict[str, np.ndarray]:
    """A recorded demonstration (:func:`record_demonstrations`, or a live session's recording of the same
    topics) played back time-synchronised: :class:`~myolearn.io.rosbag.Playback` reads every topic, and each
    step ``k`` (``k / rate`` s after the first stamp; ``rate`` None: the session's ``rate_hz``) takes from each
    the last message stamped at or before it (sample-and-hold, as a live session's
    :class:`~myolearn.runtime.live.sources.PlaybackSource` does), the object the last activity event named.

    Returns the arrays :func:`myolearn.papers.vasan2017.replication.demonstrations` gives (``elbow``, ``d_elbow``,
    ``emg_diff``, the three targets, ``class``, ``class_confidence``, ``object``; not ``intent``, which is no
    recorded stream). A missing topic, a step before a topic's first message, or an activity that names no
    object is a :class:`~myolearn.io.rosbag.PlaybackError` naming the recording and the topic.
    """
    from ...io.rosbag import Playback, PlaybackError

    pb = Playback(folder)
    if rate is None:
        rate = pb.metadata.get("rate_hz")
        if not isinstance(rate, int | float) or not rate > 0:
            raise PlaybackError(pb.source, "no rate_hz in session.json: give the rate (Hz)")
    topics = [ARM_TOPIC, *DEMO_STREAMS]
    tracks = pb.load(topics)
    for topic in topics:
        if topic not in tracks:
            raise PlaybackError(pb.source, f"no {topic!r} messages (the recording has {sorted(tracks)})")
    first = min(int(tr.ns[0]) for tr in tracks.values())
    last = max(int(tr.ns[-1]) for tr in tracks.values())
    T = int(np.floor((last - first) / 1e9 * rate + 0.5)) + 1
    grid = first + np.round(np.arange(T) / rate * 1e9).astype(np.int64)
    rows = {}
    for topic, tr in tracks.items():
        rows[topic] = tr.index_at(grid)
        if rows[topic][0] < 0:
            raise PlaybackError(pb.source, f"topic {topic!r}: no message at or before the first step ({first} ns)")
    arm, act = tracks[ARM_TOPIC], tracks["/source/activity"]
    e = list(arm.labels).index("elbow") if "elbow" in arm.labels else None
    if e is None or arm.velocity is None:
        raise PlaybackError(pb.source, f"topic {ARM_TOPIC!r}: no elbow position and velocity ({list(arm.labels)})")
    names = [str(v) for v in act.values]
    unknown = sorted(set(names) - set(_OBJECT_OF))
    if unknown:
        raise PlaybackError(pb.source, f"topic '/source/activity': {unknown} name no object ({sorted(_OBJECT_OF)})")
    i = rows[ARM_TOPIC]
    out = {"elbow": arm.values[i, e], "d_elbow": arm.velocity[i, e]}
    out["emg_diff"] = tracks["/source/emg"].values[rows["/source/emg"], 0]
    tgt = tracks["/source/demonstration"].values[rows["/source/demonstration"]]
    out.update({j: tgt[:, n] for n, j in enumerate(DEMO_JOINTS)})
    cls = tracks["/source/class"].values[rows["/source/class"]]
    out["class"], out["class_confidence"] = cls[:, 0].astype(np.int64), cls[:, 1]
    out["object"] = np.array([_OBJECT_OF[n] for n in names], dtype=np.int64)[rows["/source/activity"]]
    return out
