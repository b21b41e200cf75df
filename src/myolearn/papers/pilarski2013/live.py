"""The 2013 paper's live parts: its simulated user as a source, its wrist target as a task.

==========================  ========================================================================
part                        what it gives
==========================  ========================================================================
:class:`Subject2013Source`  the closed-loop virtual user (:class:`~myolearn.control.Subject2013`),
                            stepped live: EMG channel differences and the cued pose
:class:`WristTargetTask`    the 2013 wrist target, a function of the elbow's and hand's history
==========================  ========================================================================

Both stand behind the runtime's :class:`~myolearn.runtime.live.base.Source`
and :class:`~myolearn.runtime.live.base.Task`: the runtime knows nothing of them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ...control import WristTarget
from ...control.cues import CueSchedule
from ...runtime.live.base import ArmState, Source, StreamSpec, Task, joint_indices

__all__ = ["Subject2013Source", "WristTargetTask"]


class Subject2013Source(Source):
    """The 2013 closed-loop virtual user (:class:`~myolearn.control.Subject2013`), stepped live.

    Each read the subject sees the arm's elbow and hand (with its visual
    delay) and produces EMG; the source gives the device's decoded channel
    differences ``ch12 = MAV_1 - MAV_2`` and ``ch34 = MAV_3 - MAV_4``
    (normalised MAV, clipped to [-1, 1]), as :class:`~myolearn.control.envs.WristEnv`
    does, and the cued pose (an event when it changes). ``seed`` is seeded
    like ``WristEnv.reset(seed=seed)``, so a live run sees the replication's user.
    """

    def __init__(
        self, rate: float, seed: int = 0, elbow: str = "elbow", hand: str = "hand", emg=None, **subject_kwargs: Any
    ) -> None:
        from gymnasium.utils import seeding

        from ...control import MAV_SCALE, Subject2013

        rng, _ = seeding.np_random(int(seed))
        self.subject = Subject2013(1.0 / float(rate), emg=emg, seed=int(rng.integers(2**31)), **subject_kwargs)
        self._mav_scale = MAV_SCALE
        self.seed, self.rate = int(seed), float(rate)
        self.joint_names = (elbow, hand)
        self._ij: tuple[int, int] | None = None
        self._d = np.zeros(2)
        self._cue: tuple[str, str] | None = None
        self.streams = (
            StreamSpec("emg", ("ch12", "ch34"), "a.u.", description="normalised MAV differences"),
            StreamSpec("cue", kind="event", description="the cued elbow and hand pose, when it changes"),
        )

    def bind(self, arm_joints: Sequence[str], streams: Mapping[str, StreamSpec]) -> None:
        """Where the elbow and hand are among the arm's joints."""
        self._ij = tuple(int(i) for i in joint_indices(arm_joints, self.joint_names, "the simulated 2013 user"))

    def read(self, t: float, arm: ArmState) -> dict[str, Any]:
        if self._ij is None:
            raise RuntimeError("Subject2013Source.bind() was not called")
        st = self.subject.step(float(arm.position[self._ij[0]]), float(arm.position[self._ij[1]]))
        mav = np.abs(st.emg).mean(axis=0) / self._mav_scale
        self._d[0] = min(max(mav[0] - mav[1], -1.0), 1.0)
        self._d[1] = min(max(mav[2] - mav[3], -1.0), 1.0)
        cue = None
        if st.cue != self._cue:
            self._cue = st.cue
            cue = f"{st.cue[0]} elbow, {st.cue[1]} hand"
        return {"emg": self._d, "cue": cue}

    def cue(self, t: float) -> dict[str, Any] | None:
        if self._cue is None:
            return None
        s = self.subject
        return {
            "now": f"{self._cue[0]} elbow, {self._cue[1]} hand",
            "next": None,
            "next_at": t + max(0.0, s.next_cue_at - s.t),
        }

    def describe(self) -> dict[str, Any]:
        return {"type": type(self).__name__, "subject": "simulated 2013 user", "seed": self.seed, "rate_hz": self.rate}


class WristTargetTask(Task):
    """The 2013 wrist target (:class:`~myolearn.control.WristTarget`) from the arm's elbow and hand.

    ``cues``: a source with a ``cue`` method (the simulated user), or a
    :class:`CueSchedule` of poses for a person, or None.
    """

    def __init__(
        self, joints: Sequence[str] = ("elbow", "hand", "wrist"), cues: Any = None, tolerance: float = 0.1
    ) -> None:
        self.elbow, self.hand, self.wrist = joints
        self.target = WristTarget(tolerance)
        self.cues = cues
        self._ij: tuple[int, int] | None = None
        self._out = np.zeros(1)
        self.streams = (StreamSpec("targets", (self.wrist,), "rad", description="the wrist target"),)

    def bind(self, arm_joints: Sequence[str], streams: Mapping[str, StreamSpec]) -> None:
        self._ij = tuple(int(i) for i in joint_indices(arm_joints, (self.elbow, self.hand), "the 2013 wrist target"))

    def read(self, t: float, values: Mapping[str, Any], arm: ArmState) -> dict[str, Any]:
        if self._ij is None:
            raise RuntimeError("WristTargetTask.bind() was not called")
        self._out[0] = self.target(float(arm.position[self._ij[0]]), float(arm.position[self._ij[1]]))
        return {"targets": self._out}

    def cue(self, t: float) -> dict[str, Any] | None:
        if isinstance(self.cues, CueSchedule):
            c = self.cues.at(t)
            return {"now": c.now, "next": c.next, "next_at": c.next_at}
        f = getattr(self.cues, "cue", None)
        return f(t) if f is not None else None

    def describe(self) -> dict[str, Any]:
        return {
            "type": type(self).__name__,
            "joints": [self.elbow, self.hand, self.wrist],
            "tolerance": self.target.tolerance,
        }
