"""Tasks of a live session: the targets and the cue of each step.

=========================  ==========================================================================
task                       targets
=========================  ==========================================================================
:class:`SourceTargets`     a stream of the source (a recording's or a simulated subject's targets, a
                           training arm's demonstrated angles); the cue from the source
:class:`CueTargets`        a cue schedule with a target pose per activity (the 2011 protocol with a
                           person: reach, relax, retract, a new one every 10 s)
=========================  ==========================================================================

Every task gives ``targets``, labelled by the arm joints they are for (rad),
so the console can draw the target pose over the arm.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ...control.cues import CueSchedule
from .base import ArmState, StreamSpec, Task

__all__ = ["SourceTargets", "CueTargets"]


class SourceTargets(Task):
    """Targets copied from a source stream (``topic``); the cue is the source's (if it has one)."""

    def __init__(
        self,
        topic: str,
        joints: Sequence[str],
        source: Any = None,
        transform: Mapping[str, tuple[float, float]] | None = None,
    ) -> None:
        self.topic, self.joints = topic, tuple(joints)
        self.source = source
        # per joint: target = a + b * value (e.g. a hand's open fraction to its angle); identity by default
        self.transform = np.array([(transform or {}).get(j, (0.0, 1.0)) for j in self.joints])
        self._out = np.zeros(len(self.joints))
        self.streams = (StreamSpec("targets", self.joints, "rad", description=f"targets from {topic}"),)

    def read(self, t: float, values: Mapping[str, Any], arm: ArmState) -> dict[str, Any]:
        v = values[self.topic]
        np.multiply(v, self.transform[:, 1], out=self._out)
        self._out += self.transform[:, 0]
        return {"targets": self._out}

    def cue(self, t: float) -> dict[str, Any] | None:
        f = getattr(self.source, "cue", None)
        return f(t) if f is not None else None

    def describe(self) -> dict[str, Any]:
        return {"type": type(self).__name__, "from": self.topic, "joints": list(self.joints)}


class CueTargets(Task):
    """Targets from a cue schedule: each activity's pose (joint -> rad), the cue shown to the subject.

    The cue's name is an event (``cue``) when it changes, recorded with the
    session; :meth:`cue` gives now, next and when, for the console.
    """

    def __init__(self, schedule: CueSchedule, poses: Mapping[str, Mapping[str, float]]) -> None:
        missing = [a for a in schedule.activities if a not in poses]
        if missing:
            raise ValueError(f"no target pose for activities {missing}")
        self.schedule = schedule
        self.joints = tuple(next(iter(poses.values())))
        self.poses = {a: np.array([poses[a][j] for j in self.joints], dtype=np.float64) for a in poses}
        self._last: str | None = None
        self.streams = (
            StreamSpec("targets", self.joints, "rad", description="the cued activity's pose"),
            StreamSpec("cue", kind="event", description="the cued activity, when it changes"),
        )

    def read(self, t: float, values: Mapping[str, Any], arm: ArmState) -> dict[str, Any]:
        c = self.schedule.at(t)
        cue = None
        if c.now != self._last:
            self._last = cue = c.now
        return {"targets": self.poses[c.now], "cue": cue}

    def cue(self, t: float) -> dict[str, Any]:
        c = self.schedule.at(t)
        return {"now": c.now, "next": c.next, "next_at": c.next_at}

    def describe(self) -> dict[str, Any]:
        return {
            "type": type(self).__name__,
            "activities": list(self.schedule.activities),
            "interval_s": list(self.schedule.interval),
            "poses": {a: dict(zip(self.joints, p.tolist(), strict=True)) for a, p in self.poses.items()},
        }
