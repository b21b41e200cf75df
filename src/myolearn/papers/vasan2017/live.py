"""Vasan and Pilarski's live parts: the simulated demonstrator as a source, the controller that learns from it.

==============================  ====================================================================
part                            what it does
==============================  ====================================================================
:class:`DemonstrationSource`    the demonstrator, closed-loop on the arm's elbow: EMG, the training
                                arm's angles, the camera's object class
:class:`DemonstrationController`  the elbow by proportional control; the wrist and hand copy the
                                training arm or follow the GVFs' predictions; the GVFs learn
==============================  ====================================================================
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ...features import TileCoder
from ...learn import GVF, Horde
from ...runtime.live.base import ArmState, Controller, Source, StreamSpec, joint_indices
from ...runtime.live.controllers import Observation, Predictions
from .demonstrations import DEMO_STREAMS
from .demonstrator import DEMO_JOINTS, ELBOW_CONTROL_VASAN, OBJECT_NAMES, Demonstrator
from .system import ControllerVasanOptions, camera_classes, coder_vasan

__all__ = ["DemonstrationSource", "DemonstrationController", "live_parts"]

_NO_CLASS = np.zeros(2)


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


def _bento_limits(joints: Sequence[str]) -> np.ndarray:
    from ...arms import BentoArm

    arm = BentoArm()
    return np.array([arm.limits[arm.index(j)] for j in joints])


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
