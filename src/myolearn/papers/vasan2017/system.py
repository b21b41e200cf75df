"""Vasan and Pilarski, defined once: the hashed tile coder, the three GVFs, the live demonstration parts.

The paper (Sec. IV): three GVFs predict the wrist rotation, wrist flexion
and hand targets demonstrated by a training arm, at a 1 s time scale
(gamma = 0.99 at 100 Hz), from the elbow's angle and velocity, the object
class seen by a camera and the EMG difference; TD(lambda) with accumulating
traces, lambda = 0.7, alpha = 0.1/m, over 32 tilings at N = 10 hashed into
8192 features plus a bias (m = 33). Normalised predictions ``P (1 - gamma)``
are on the targets' own scale. The replication
(:mod:`myolearn.papers.vasan2017.replication`) and the live preset ``vasan2017/lfd``
build them here.

Live (the preset, on the Bento Arm as in the paper): the elbow moves by
proportional myoelectric control, the wrist rotation, wrist flexion and
hand copy the training arm ("direct teleoperation") or, with
``act_on_predictions``, follow the GVFs' predictions instead; the
predictions are published. The hand's demonstrated open fraction (0
closed, 1 open) is mapped onto the Bento hand's range.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field, field_validator

from ...config import ConfigModel
from ...features import TileCoder, Tiling
from ...learn import GVF, Horde
from ...runtime.live.base import ArmState, Controller, Source, StreamSpec, joint_indices
from ...runtime.live.controllers import Observation, Predictions
from .demonstrator import DEMO_JOINTS, ELBOW_CONTROL_VASAN, OBJECT_NAMES, Demonstrator

__all__ = [
    "VasanParams",
    "CLASS_RANGE",
    "ControllerVasanOptions",
    "coder_vasan",
    "horde_vasan",
    "camera_classes",
    "DemonstrationSource",
    "DemonstrationController",
    "ELBOW_RANGE",
    "DEMO_STREAMS",
    "ARM_TOPIC",
    "record_demonstrations",
    "play_demonstrations",
]

#: the replication's elbow input range (rad): its simulated elbow moves in [0, 1.6]
ELBOW_RANGE = (0.0, 1.6)
_NO_CLASS = np.zeros(2)


#: the object class's range as a continuous input (``vision_encoding="continuous"``): 0 (none) to 3
CLASS_RANGE = (0.0, 3.0)
VisionEncoding = Literal["continuous", "context"]


class VasanParams(ConfigModel):
    """The GVFs' parameters (the paper's values by default).

    ``vision_encoding``: how the tile coder takes the object class (0 none, 1-3).

    - ``"continuous"`` (the default, the paper's reading): "4 continuous signals were provided to the tile
      coder", the class among them. The class is tiled like the other three inputs, normalised over
      :data:`CLASS_RANGE` (0 to 3) into N = 10 tiles with the tilings' offsets. A tile spans 3/N = 0.3
      class units, so at N = 10 (any N >= 6) no two classes share a tile on any tiling: the partition of
      the input space is the context reading's and only the hashed indices (so the hash collisions)
      differ. Below N = 6 neighbouring classes share tiles on some tilings (generalisation between them).
    - ``"context"`` (this project's reading before issue 12): the class is an integer input picking one of 4
      slabs of each tiling directly, with no offsets and no generalisation between classes.
    """

    gamma: float = Field(0.99, ge=0, lt=1, description="1 s at 100 Hz")
    lambda_: float = Field(0.7, ge=0, le=1)
    alpha: float = Field(0.1, gt=0, description="step size x m")
    tilings: int = Field(32, ge=1)
    resolution: int = Field(10, ge=1)
    memory: int = Field(8192, ge=1, description="features the tilings are hashed into (plus a bias)")
    vision_encoding: VisionEncoding = Field(
        "continuous",
        description="the object class tiled as a continuous input over [0, 3] (the paper's 4 continuous "
        "signals) or as an integer context input (one slab per class)",
    )


def coder_vasan(params: VasanParams, elbow: tuple[float, float] = ELBOW_RANGE) -> TileCoder:
    """(elbow angle (rad), elbow velocity (rad/s, [-1.5, 1.5]), object class 0-3, EMG difference ([-1, 1]))
    hashed into ``memory`` + a bias; the class tiled as ``params.vision_encoding`` says (:class:`VasanParams`)."""
    context = params.vision_encoding == "context"
    return TileCoder(
        [tuple(elbow), (-1.5, 1.5), (0, 0) if context else CLASS_RANGE, (-1.0, 1.0)],
        [Tiling((0, 1, 2, 3), params.resolution, params.tilings)],
        integer_inputs={2: 4} if context else None,
        memory_size=params.memory,
    )


def horde_vasan(params: VasanParams, coder: TileCoder) -> Horde:
    """The three GVFs (wrist rotation, wrist flexion, hand), accumulating traces ``e <- gamma lambda e + x``."""
    m = coder.n_active
    return Horde(
        coder.n_features, [GVF(j, params.gamma, params.lambda_, params.alpha / m, "accumulating") for j in DEMO_JOINTS]
    )


def camera_classes(objects: np.ndarray, rate: float, fps: float, classifier, renderer) -> tuple[np.ndarray, np.ndarray]:
    """The camera's view of a demonstration: a rendered frame every 1/fps s, classified by colour, held between
    frames; returns (class per step, confidence per step)."""
    T = len(objects)
    every = max(1, int(round(rate / fps)))
    cls = np.empty(T, dtype=np.int64)
    conf = np.empty(T)
    for t in range(0, T, every):
        det = classifier(renderer.render(int(objects[t])))
        cls[t : t + every], conf[t : t + every] = det.label, det.confidence
    return cls, conf


# ---------------------------------------------------------------------------- rosbag2: the paper's workflow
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


class ControllerVasanOptions(ConfigModel):
    """The Vasan live controller: the GVFs, and what moves the wrist and hand."""

    kind: Literal["vasan2017"] = "vasan2017"
    checkpoint: Path | None = Field(None, description="start from this checkpoint (this preset's Horde)")
    learn: bool = True
    seed: int = Field(0, ge=0)
    vision: bool = Field(True, description="false: the object class input held at 0 (the paper's comparison)")
    act_on_predictions: bool = Field(
        False, description="move the wrist and hand towards the predictions instead of copying the training arm"
    )
    gain: float = Field(8.0, gt=0, description="1/s: the wrist's and hand's drive towards their goal")
    elbow: tuple[float, float] = Field(
        (0.0, 0.85),
        description="the simulated demonstrator's rest and lifted elbow (rad, inside the Bento Arm's range)",
    )
    learner: VasanParams = VasanParams()

    @field_validator("elbow")
    @classmethod
    def _elbow(cls, v):
        if not v[0] < v[1]:
            raise ValueError(f"the lifted elbow must be above the rest angle, got {list(v)}")
        return v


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


class DemonstrationSource(Source):
    """The simulated demonstrator, closed-loop on the arm's elbow, with its training arm's targets and a camera.

    Streams: ``emg`` (biceps - triceps MAV), ``demonstration`` (the training
    arm: wrist rotation and flexion in rad, the hand's open fraction),
    ``class`` (the object label 0-3 seen by the camera and the classifier's
    confidence; omitted when a real camera gives it) and ``activity`` (the
    object, when it changes).
    """

    def __init__(
        self,
        demonstrator: Demonstrator,
        classes: tuple[np.ndarray, np.ndarray] | None,
        elbow: str = "elbow",
        info: Mapping[str, Any] | None = None,
    ) -> None:
        self.dem = demonstrator
        self.classes = classes
        self.elbow = elbow
        self._e: int | None = None
        self._emg = np.zeros(1)
        self._cls = np.zeros(2)
        self._last_obj = -1
        self.info = dict(info or {})
        self.streams = tuple(spec for spec in DEMO_STREAMS.values() if classes is not None or spec.name != "class")

    def bind(self, arm_joints: Sequence[str], streams: Mapping[str, StreamSpec]) -> None:
        self._e = int(joint_indices(arm_joints, (self.elbow,), "the simulated demonstrator")[0])

    def read(self, t: float, arm: ArmState) -> dict[str, Any]:
        k = self.dem.k % self.dem.T
        self._emg[0] = self.dem.step(float(arm.position[self._e]))
        obj = int(self.dem.object[k])
        out: dict[str, Any] = {
            "emg": self._emg,
            "demonstration": self.dem.targets[k],
            "activity": OBJECT_NAMES[obj] if obj != self._last_obj else None,
        }
        self._last_obj = obj
        if self.classes is not None:
            self._cls[0], self._cls[1] = self.classes[0][k], self.classes[1][k]
            out["class"] = self._cls
        return out

    def cue(self, t: float) -> dict[str, Any] | None:
        if self._last_obj < 0:
            return None
        k = self.dem.k % self.dem.T
        later = np.flatnonzero(self.dem.object[k:] != self._last_obj)
        nxt = int(self.dem.object[k + later[0]]) if len(later) else int(self.dem.object[0])
        steps = int(later[0]) if len(later) else self.dem.T - k
        return {
            "now": f"demonstrate: {OBJECT_NAMES[self._last_obj]}",
            "next": f"demonstrate: {OBJECT_NAMES[nxt]}",
            "next_at": t + steps / self.dem.rate,
        }

    def describe(self) -> dict[str, Any]:
        return {
            "type": type(self).__name__,
            "demonstrator": "simulated",
            "steps": self.dem.T,
            "elbow": [self.dem.rest, self.dem.up],
            **self.info,
        }


class DemonstrationController(Controller):
    """The elbow by proportional myoelectric control; the wrist and hand copy the training arm (or follow the
    predictions); three GVFs predict the demonstrated angles (see the module docstring)."""

    joints = ("elbow", *DEMO_JOINTS)
    command_unit = "rad/s"

    def __init__(
        self, horde: Horde, coder: TileCoder, options: ControllerVasanOptions, limits: np.ndarray, preset: str
    ) -> None:
        super().__init__()
        self.options, self.preset = options, preset
        arm = "/arm/joint_states"
        inputs = Observation(
            [(arm, "elbow"), (arm, "elbow", "velocity"), ("/source/class", "label"), ("/source/emg", "emg_diff")]
        )
        cumulants = Observation([("/task/targets", j) for j in DEMO_JOINTS])
        self.predictions = Predictions(horde, coder, inputs, cumulants)
        self.vision = options.vision
        self.needs = (arm, "/source/emg", "/source/class", "/task/targets")
        self.limits = np.asarray(limits, dtype=np.float64)  # (4, 2) of the commanded joints, rad
        self.command = np.zeros(len(self.joints))
        self.streams = (
            StreamSpec(
                "command",
                self.joints,
                "rad/s",
                description="elbow: proportional control; wrist and hand: towards the demonstration or the predictions",
            ),
            StreamSpec("predictions", DEMO_JOINTS, "rad", description="normalised predictions P (1 - gamma)"),
            StreamSpec("cumulants", DEMO_JOINTS, "rad", description="the demonstrated angles the GVFs predict"),
            StreamSpec("td_error", DEMO_JOINTS, "1", description="the GVFs' TD errors"),
        )

    @property
    def learners(self) -> dict[str, Any]:
        return {"predictions": self.predictions.horde}

    @property
    def coders(self) -> dict[str, Any]:
        return {"predictions": self.predictions.coder.config()}

    def bind(self, arm_joints: Sequence[str], streams: Mapping[str, StreamSpec]) -> None:
        self.predictions.bind(streams)
        self._j = joint_indices(arm_joints, self.joints, "the demonstration controller")

    def warm_up(self) -> None:
        """Compile the kernels (a tiny Horde on a miniature of the coder) before the clock starts."""
        c = self.predictions.coder.miniature()
        h = Horde(c.n_features, [GVF("w", 0.5, 0.5, 0.1, "accumulating")])
        x = c.indices(np.zeros(c.n_inputs))
        h.update(x, np.zeros(1), x)
        h.predict(x)

    def _act(self, values: Mapping[str, Any], arm: ArmState) -> np.ndarray:
        pr = self.predictions
        pr.learning = self.learning
        if not self.vision:  # the object class held at 0: the same coder, no context
            values = {**values, "/source/class": _NO_CLASS}
        P = pr.step(values)
        goal = P if self.options.act_on_predictions else values["/task/targets"]
        pos = arm.position
        out = self.command
        out[0] = ELBOW_CONTROL_VASAN(float(values["/source/emg"][0]))
        for i in range(len(DEMO_JOINTS)):
            g = min(max(float(goal[i]), self.limits[i + 1, 0]), self.limits[i + 1, 1])
            out[i + 1] = self.options.gain * (g - float(pos[self._j[i + 1]]))
        return out

    def start(self, t: float, values: Mapping[str, Any], arm: ArmState) -> np.ndarray:
        return self._act(values, arm)

    def step(self, t: float, reward: float, values: Mapping[str, Any], arm: ArmState) -> np.ndarray:
        return self._act(values, arm)

    def last(self) -> Mapping[str, Any]:
        pr = self.predictions
        return {
            "command": self.command,
            "predictions": pr.normalized,
            "cumulants": pr.cumulants.out,
            "td_error": pr.delta,
        }

    def describe(self) -> dict[str, Any]:
        return {
            "type": type(self).__name__,
            "preset": self.preset,
            "options": self.options.to_json(),
            "predictions": self.predictions.horde.params() | {"n_active": self.predictions.coder.n_active},
        }


# ---------------------------------------------------------------------------- live
def _bento_limits(joints: Sequence[str]) -> np.ndarray:
    from ...arms import BentoArm

    arm = BentoArm()
    return np.array([arm.limits[arm.index(j)] for j in joints])


def learners(cfg) -> dict[str, Any]:
    """The preset's fresh Horde, over the replication's coder (so a replication's checkpoint fits it)."""
    o = cfg.controller
    return {"predictions": horde_vasan(o.learner, coder_vasan(o.learner))}


def coders(cfg) -> dict[str, Any]:
    """The coders of the preset's Hordes (a Horde does not hold its coder: a checkpoint records it)."""
    return {"predictions": coder_vasan(cfg.controller.learner).config()}


def live_parts(preset, cfg, source, learned: dict):
    """Source (the simulated demonstrator if None), task, reward and controller of a Vasan live session."""
    from ...runtime.live.rewards import NoReward
    from ...runtime.live.tasks import SourceTargets
    from ...signals import ColourClassifier, SceneRenderer

    rate = cfg.rate or preset.rate
    o = cfg.controller
    lim = _bento_limits(DemonstrationController.joints)
    if source is None:
        dem = Demonstrator(rate, cfg.input.minutes / 3.0, cfg.input.seed, elbow=o.elbow)
        classes = None
        if cfg.camera is None:  # the camera simulated: frames classified at 5 fps (the replication: 50), precomputed
            calib = SceneRenderer(60, 80, seed=cfg.input.seed + 101)
            frames, labels = zip(*[(calib.render(k % 4), k % 4) for k in range(120)], strict=True)
            clf = ColourClassifier().fit(frames, labels)
            classes = camera_classes(dem.object, rate, 5.0, clf, SceneRenderer(60, 80, seed=cfg.input.seed + 11))
        source = DemonstrationSource(dem, classes, info={"seed": cfg.input.seed})
    hand_lo, hand_hi = lim[-1]
    task = SourceTargets(
        "/source/demonstration", DEMO_JOINTS, source, transform={"hand": (float(hand_lo), float(hand_hi - hand_lo))}
    )
    coder = coder_vasan(o.learner)  # the replication's elbow range [0, 1.6] rad holds the Bento Arm's [-0.61, 1.0]
    controller = DemonstrationController(learned["predictions"], coder, o, lim, preset.name)
    controller.learning = o.learn
    return source, task, NoReward(), controller
