"""The parts of a live session and what each declares (in the spirit of dm_env's specs).

A session steps its parts at a fixed rate, in this order each step:

=============  ==============================================================  ======================
part           does                                                            examples
=============  ==============================================================  ======================
``source``     reads the person (or a recording): EMG features, the camera     simulated subject,
               class, recorded targets                                          playback, LSL, camera
``arm``        reports joint angles (rad) and velocities (rad/s)               simulated Smart Arm,
                                                                                2013 arm, Bento Arm,
                                                                                a Dynamixel bus
``task``       the targets and the cue now (from the source, a cue schedule,   2011 cues, 2013 wrist
               or a function of the arm)                                        target function
``reward``     the reward for the last action                                   goal, error, human
``controller`` a learner and its observation function: the next command        2011 actor-critic,
                                                                                2013 controllers,
                                                                                Vasan's GVFs
=============  ==============================================================  ======================

then the arm is commanded and the hooks (recording, publishing, the
console) see the step. Each part declares the streams it produces as
:class:`StreamSpec` s (name, channel labels, units); a stream's topic is
``/<part>/<name>`` (``/source/emg``, ``/arm/joint_states``), and what is
recorded and shown is derived from the specs. A step's values are one
mapping from topic to value, which every part reads by topic.

Every part is a context manager: the session enters them in one
``ExitStack``, so whatever fails, the arm stops (zero velocity, torque off)
first, the checkpoint is saved next, and the recording is closed last.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

__all__ = [
    "StreamSpec",
    "Part",
    "joint_indices",
    "ArmState",
    "Source",
    "Arm",
    "Task",
    "Reward",
    "Controller",
    "Hook",
    "Command",
    "SessionInfo",
    "COMMANDS",
    "topic",
]

KINDS = ("array", "joint_state", "event", "image")


@dataclass(frozen=True)
class StreamSpec:
    """One stream a part produces: ``name``, channel ``labels`` and their ``units``.

    ``kind`` is ``"array"`` (a float vector, one value per label),
    ``"joint_state"`` (labels are joint names; positions in rad, velocities
    in rad/s), ``"event"`` (a text, when something happens) or ``"image"``
    (a camera frame; ``labels`` empty).
    """

    name: str
    labels: tuple[str, ...] = ()
    units: tuple[str, ...] = ()
    kind: str = "array"
    description: str = ""

    def __post_init__(self) -> None:
        if not self.name or "/" in self.name:
            raise ValueError(f"stream name must be non-empty without '/', got {self.name!r}")
        if self.kind not in KINDS:
            raise ValueError(f"stream {self.name!r}: kind must be one of {KINDS}, got {self.kind!r}")
        object.__setattr__(self, "labels", tuple(self.labels))
        units = (self.units,) * len(self.labels) if isinstance(self.units, str) else tuple(self.units)
        object.__setattr__(self, "units", units)
        if self.kind in ("array", "joint_state"):
            if not self.labels:
                raise ValueError(f"stream {self.name!r}: an {self.kind} stream needs channel labels")
            if len(set(self.labels)) != len(self.labels):
                raise ValueError(f"stream {self.name!r}: channel labels must be unique, got {self.labels}")
            if len(self.units) != len(self.labels):
                raise ValueError(f"stream {self.name!r}: {len(self.labels)} labels but {len(self.units)} units")

    @property
    def size(self) -> int:
        return len(self.labels)

    def describe(self) -> dict[str, Any]:
        """JSON description (for recordings' metadata and the console)."""
        return {
            "name": self.name,
            "labels": list(self.labels),
            "units": list(self.units),
            "kind": self.kind,
            "description": self.description,
        }


def topic(part: str, name: str) -> str:
    """The topic of a part's stream: ``/<part>/<name>``."""
    return f"/{part}/{name}"


def joint_indices(arm_joints: Sequence[str], names: Sequence[str], who: str) -> np.ndarray:
    """Where the joints ``names`` are among the arm's joints; ValueError naming ``who`` and what is missing."""
    arm_joints = list(arm_joints)
    missing = [n for n in names if n not in arm_joints]
    if missing:
        raise ValueError(f"{who} needs the joint(s) {missing}, which the arm does not have (its joints: {arm_joints})")
    return np.array([arm_joints.index(n) for n in names], dtype=np.int64)


class Part:
    """What every part shares: its ``part`` name (the topics' prefix), its streams, open and close."""

    part: ClassVar[str] = ""
    streams: tuple[StreamSpec, ...] = ()

    def __enter__(self):
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Release what the part holds (idempotent)."""

    def describe(self) -> dict[str, Any]:
        """JSON facts about the part (recorded in the session's metadata, shown by the console)."""
        return {"type": type(self).__name__}

    def bind(self, arm_joints: Sequence[str], streams: Mapping[str, StreamSpec]) -> None:
        """Told the arm's joints and every stream by topic before the loop: parts that read joints or
        channels by name resolve them here (and raise ValueError naming what is missing)."""

    def topics(self) -> dict[str, StreamSpec]:
        return {topic(self.part, s.name): s for s in self.streams}


@dataclass
class ArmState:
    """Joint angles (rad) and angular velocities (rad/s) of an arm's joints, in its order."""

    position: np.ndarray
    velocity: np.ndarray


class Source(Part):
    """What the session reads from the person, or from a recording.

    ``read`` returns the step's values by stream name (each a float vector,
    a text or a frame), or None when the source has ended (the end of a
    recording). ``arm`` is the arm's state now: a simulated subject sees it
    (a person sees the real arm). :meth:`start` is called right before the
    first step. A live source (LSL) sets
    :attr:`fresh` when new data arrived since the last read, which feeds
    the session's stall watchdog.
    """

    part = "source"
    live: bool = False
    fresh: bool = True

    def start(self) -> None:
        """The clock starts: called right before the first step (a video file starts playing here)."""

    def read(self, t: float, arm: ArmState) -> Mapping[str, Any] | None:  # pragma: no cover - abstract
        raise NotImplementedError


class Arm(Part):
    """An arm: joints with position limits, read in rad, commanded by velocity.

    Commands are in rad/s or in the arm's native unit (:attr:`native_unit`,
    for example ``"ax12"`` speed units of 0.111 rpm); the arm converts and
    enforces its limits, so a command never drives a joint past them.
    :meth:`command` returns what was sent, in native units. :meth:`stop`
    commands zero velocity on every joint; :meth:`close` stops and turns
    the torque off.
    """

    part = "arm"
    joints: tuple[str, ...] = ()
    native_unit: str = "rad/s"

    @property
    def limits(self) -> np.ndarray:  # pragma: no cover - abstract
        """(n_joints, 2) position limits in rad."""
        raise NotImplementedError

    def to_native(self, velocity: np.ndarray) -> np.ndarray:
        """rad/s -> native units (identity for an arm commanded in rad/s)."""
        return np.asarray(velocity, dtype=np.float64)

    def from_native(self, units: np.ndarray) -> np.ndarray:
        """Native units -> rad/s."""
        return np.asarray(units, dtype=np.float64)

    def read(self) -> ArmState:  # pragma: no cover - abstract
        raise NotImplementedError

    def command(self, velocity: np.ndarray, unit: str = "rad/s") -> np.ndarray:  # pragma: no cover - abstract
        """Velocity of every joint (in ``unit``: "rad/s" or :attr:`native_unit`); returns what was sent."""
        raise NotImplementedError

    def stop(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def index(self, name: str) -> int:
        try:
            return self.joints.index(name)
        except ValueError:
            raise KeyError(f"the arm has no joint {name!r}; its joints are {list(self.joints)}") from None


class Task(Part):
    """The targets and the cue of each step: from the source, a cue schedule or the arm."""

    part = "task"

    def read(self, t: float, values: Mapping[str, Any], arm: ArmState) -> Mapping[str, Any]:
        return {}

    def cue(self, t: float) -> dict[str, Any] | None:
        """What the subject should do now and next: ``{"now": str, "next": str | None, "next_at": float | None}``
        (``next_at``: the session time, s, of the next cue)."""
        return None


class Reward(Part):
    """The reward ``r_{t+1}`` for the last action, from this step's values and the arm."""

    part = "reward"
    human: bool = False

    def __call__(self, t: float, values: Mapping[str, Any], arm: ArmState) -> float:  # pragma: no cover
        raise NotImplementedError

    def press(self, value: float, t: float) -> None:
        """A trainer's key press (human reward only)."""
        raise ValueError(f"{type(self).__name__} takes no key presses (only the human reward does)")

    def last(self) -> Mapping[str, Any]:
        """This step's values by stream name (the reward, and for a human reward its presses)."""
        return {}


class Controller(Part):
    """A learner and its observation function: reads the step's values, learns, commands joints.

    :attr:`joints` names the arm joints it commands, in :attr:`command_unit`
    (the other joints get zero velocity); :attr:`needs` names the topics it
    reads (checked against the other parts' streams before anything moves).
    :attr:`learners` are what a checkpoint saves and restores. Setting
    :attr:`learning` False keeps acting with what was learned.
    """

    part = "controller"
    joints: tuple[str, ...] = ()
    command_unit: str = "rad/s"
    needs: tuple[str, ...] = ()
    stages: tuple[str, ...] = ()

    def __init__(self) -> None:
        self.learning = True
        self.stage: str | None = self.stages[-1] if self.stages else None

    @property
    def learners(self) -> dict[str, Any]:
        return {}

    @property
    def coders(self) -> dict[str, Any]:
        """The tile coders' configs of learners that do not hold their own (a Horde), saved with a checkpoint."""
        return {}

    def start(self, t: float, values: Mapping[str, Any], arm: ArmState) -> np.ndarray:  # pragma: no cover
        """The first command, from the first observation (no reward yet)."""
        raise NotImplementedError

    def step(
        self, t: float, reward: float, values: Mapping[str, Any], arm: ArmState
    ) -> np.ndarray:  # pragma: no cover - abstract
        """Learn from ``reward`` (for the last command) and the new observation; the next command."""
        raise NotImplementedError

    def last(self) -> Mapping[str, Any]:
        """This step's values by stream name (command, predictions, mu and sigma, TD error...)."""
        return {}

    def set_stage(self, stage: str) -> None:
        if stage not in self.stages:
            raise ValueError(f"stage must be one of {list(self.stages)}, got {stage!r}")
        self.stage = stage


#: what a console or a button box may ask of a session (a :class:`Command`'s ``kind``)
COMMANDS = ("press", "pause", "resume", "stop", "save", "mark", "stage")


@dataclass(frozen=True)
class Command:
    """A request from outside the loop: ``press`` (value +0.5/-0.5), ``pause`` / ``resume`` learning,
    ``stop`` (the safe stop), ``save`` a checkpoint, ``mark`` an event (text), switch ``stage`` (name).
    ``sent`` is when it was sent (seconds on :func:`time.monotonic`, or None)."""

    kind: str
    value: Any = None
    sent: float | None = None
    origin: str = ""

    def __post_init__(self) -> None:
        if self.kind not in COMMANDS:
            raise ValueError(f"command kind must be one of {COMMANDS}, got {self.kind!r}")


@dataclass
class SessionInfo:
    """What hooks learn before the loop starts: every stream by topic, the rate, the parts' descriptions."""

    streams: dict[str, StreamSpec]
    rate: float
    speed: float
    parts: dict[str, dict[str, Any]] = field(default_factory=dict)
    metadata: dict[str, Any] = field(default_factory=dict)
    stages: Sequence[str] = ()


class Hook:
    """Something that watches a session: recording, publishing, the console.

    The session calls :meth:`begin` once before the loop (slow set-up
    belongs there), :meth:`step` every step with the step's values by topic
    (it must be quick and never block; the last call, after the stop, holds
    only the arm's zero command: a hook takes the topics it finds), :meth:`event` for each event
    (cues, presses, stage switches, marks, stops), :meth:`status` about
    twice a second with the session's state (loop statistics, the cue,
    learning on or off, recording size; JSON values), :meth:`poll` every
    step for requests from outside (:class:`Command`), and :meth:`end`
    after the arm is safe and the checkpoint saved. Leaving the hook's
    context closes it; hooks are closed last.
    """

    name: str = "hook"

    def __enter__(self):
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def begin(self, info: SessionInfo) -> None:
        pass

    def step(self, t: float, values: Mapping[str, Any]) -> None:
        pass

    def event(self, t: float, text: str) -> None:
        pass

    def status(self, t: float, status: Mapping[str, Any]) -> None:
        pass

    def report(self) -> Mapping[str, Any]:
        """What this hook adds to the session's status (e.g. ``{"recording": {...}}``); must be quick."""
        return {}

    def poll(self) -> list[Command]:
        return []

    def end(self, t: float, reason: str | None, summary: Mapping[str, Any]) -> None:
        pass

    def close(self) -> None:
        pass
