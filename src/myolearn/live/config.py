"""A live session's configuration: :class:`LiveConfig` (``myolearn schema live`` prints its JSON Schema).

A configuration names a preset and overrides any part of it::

    {"preset": "pilarski2011/human",
     "input": {"kind": "lsl", "type": "EMG", "emg": {"pairs": [[0, 1], [2, 3]]}},
     "arm": {"kind": "dynamixel", "profile": "smart_arm", "port": "/dev/ttyUSB0",
             "joints": {"elbow": 2, "wrist_flexion": 4}},
     "reward": {"kind": "human", "markers": {"type": "Markers"}},
     "record": {"path": "runs/alice-1"}, "save": "runs/alice-1.npz",
     "console": {"host": "0.0.0.0", "stream_hz": 100, "origins": ["https://lab.example"]}}

Every key at every depth is checked before anything moves (an unknown key,
a wrong type or an out-of-range value is one :class:`~myolearn.config.ConfigError`
naming the key's path). The parts' models are in
:mod:`myolearn.runtime.live.config`, the console's in
:mod:`myolearn.web.settings`; :mod:`.assembly` builds the session.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal, Union

from pydantic import Field, ValidationInfo, field_validator

from ..config import ConfigModel, load_config
from ..papers import PAPERS, PRESETS, Preset, preset
from ..runtime.live.config import (
    ArmConfig,
    CalibrationConfig,
    CameraConfig,
    CueConfig,
    InputConfig,
    LoopConfig,
    PublishConfig,
    RecordConfig,
    RewardConfig,
    SimulatedArmConfig,
    SimulatedInput,
)
from ..web.settings import ConsoleConfig

__all__ = ["LiveConfig", "load_live_config", "PRESET_NAMES"]

# the papers registered when this module is first imported (the built-in ones, and any registered before)
PRESET_NAMES = tuple(PRESETS)
PresetName = Literal[PRESET_NAMES]  # type: ignore[valid-type]
_OPTIONS = tuple(p.controller_options for p in PAPERS.values() if p.presets)
ControllerOptions = Annotated[
    _OPTIONS[0] if len(_OPTIONS) == 1 else Union[_OPTIONS],  # noqa: UP007 - a union built from the registry
    Field(discriminator="kind"),
]
_DEFAULT_OPTIONS = PAPERS["pilarski2011"].controller_options


class LiveConfig(ConfigModel):
    """A live session: a preset and what to change in it (see the module docstring).

    ``duration`` is in seconds of session time (with a ``speed`` of 10, a
    60 s session takes 6 s). ``rate`` None runs at the preset's rate.
    """

    preset: PresetName = "pilarski2011/goal"
    duration: float | None = Field(None, gt=0, description="s of session time; None: until stopped")
    rate: float | None = Field(
        None, ge=30, le=1000, description="Hz; None: the preset's (2011: 200, 2013: 30, Vasan: 100)"
    )
    input: InputConfig = SimulatedInput()
    camera: CameraConfig | None = None
    arm: ArmConfig = SimulatedArmConfig()
    reward: RewardConfig | None = Field(None, description="None: the preset's reward")
    task: CueConfig = CueConfig()
    controller: ControllerOptions = Field(default_factory=_DEFAULT_OPTIONS)
    calibration: CalibrationConfig | None = None
    record: RecordConfig | None = None
    save: Path | None = Field(None, description="checkpoint written when the run ends and on the console's save")
    publish: PublishConfig | None = None
    console: ConsoleConfig = ConsoleConfig()
    loop: LoopConfig = LoopConfig()

    @classmethod
    def prepare(cls, data: dict[str, Any]) -> dict[str, Any]:
        """The controller's kind and the reward follow the preset unless given; an input without a kind is the
        simulated subject (so ``--speed`` alone works)."""
        data = dict(data)
        inp = data.get("input")
        if isinstance(inp, dict) and "kind" not in inp:
            data["input"] = {**inp, "kind": "simulated"}
        p = PRESETS.get(data.get("preset", "pilarski2011/goal"))
        if p is None:
            return data  # the preset field reports it
        ctl = data.get("controller", {})
        if isinstance(ctl, dict) and "kind" not in ctl:
            data["controller"] = {**ctl, "kind": p.paper}
        rew = data.get("reward")
        if rew is None:
            data["reward"] = {"kind": p.reward}
        elif isinstance(rew, dict) and "kind" not in rew:
            data["reward"] = {**rew, "kind": p.reward}
        return data

    @field_validator("controller")
    @classmethod
    def _controller_family(cls, v, info: ValidationInfo):
        p = PRESETS.get(info.data.get("preset", ""))
        if p is not None and v.kind != p.paper:
            raise ValueError(f"the preset {p.name} takes a {p.paper!r} controller, not {v.kind!r}")
        if v.checkpoint is not None and not Path(v.checkpoint).is_file():
            raise ValueError(f"no checkpoint file {v.checkpoint}")
        return v

    @field_validator("reward")
    @classmethod
    def _reward_family(cls, v, info: ValidationInfo):
        p = PRESETS.get(info.data.get("preset", ""))
        if p is not None and v is not None and v.kind not in p.the_paper.rewards:
            raise ValueError(
                f"the preset {p.name} takes a {' or '.join(map(repr, p.the_paper.rewards))} reward, not {v.kind!r}"
            )
        return v

    @field_validator("arm")
    @classmethod
    def _real_time_arm(cls, v, info: ValidationInfo):
        inp = info.data.get("input")
        speed = getattr(inp, "speed", 1.0)
        if v.kind == "dynamixel" and speed != 1.0:
            raise ValueError(f"a real arm runs in real time: the input's speed must be 1, not {speed}")
        return v

    @field_validator("calibration")
    @classmethod
    def _calibration_input(cls, v, info: ValidationInfo):
        inp = info.data.get("input")
        if v is not None and inp is not None and not (inp.kind in ("lsl", "xdf") or getattr(inp, "emg", None)):
            raise ValueError("calibration needs raw EMG: an 'lsl' or 'xdf' input, or a playback with 'emg'")
        return v

    @field_validator("loop")
    @classmethod
    def _loop_rate(cls, v, info: ValidationInfo):
        p = PRESETS.get(info.data.get("preset", ""))
        rate = info.data.get("rate") or (p.rate if p else 200.0)
        speed = getattr(info.data.get("input"), "speed", 1.0)
        if rate * speed > 10_000:
            raise ValueError(f"rate x speed = {rate * speed:g} steps/s is more than the loop's 10,000")
        if v.realtime is True and v.spin_seconds >= 1.0 / (rate * speed):
            raise ValueError(
                "'realtime' and 'spin': the kernel stops a SCHED_FIFO loop that never sleeps for 50 ms "
                'of every second; spin with "realtime": false, or for part of the period'
            )
        return v

    @property
    def the_preset(self) -> Preset:
        return preset(self.preset)

    @property
    def speed(self) -> float:
        return float(getattr(self.input, "speed", 1.0))


def load_live_config(source, overrides: dict[str, Any] | None = None) -> LiveConfig:
    """Read and check a live configuration (a file, a mapping or a LiveConfig): :func:`myolearn.config.load_config`."""
    return load_config(LiveConfig, source, overrides=overrides)
