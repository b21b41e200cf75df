"""``myolearn live``: one of the papers' systems on a person (or a recording) and an arm, at a fixed rate.

A configuration (:class:`LiveConfig`; ``myolearn schema live`` prints its
JSON Schema) names a preset and overrides any part of it::

    {"preset": "pilarski2011/human",
     "input": {"kind": "lsl", "type": "EMG", "emg": {"pairs": [[0, 1], [2, 3]]}},
     "arm": {"kind": "dynamixel", "profile": "smart_arm", "port": "/dev/ttyUSB0",
             "joints": {"elbow": 2, "wrist_flexion": 4}},
     "reward": {"kind": "human", "markers": {"type": "Markers"}},
     "record": {"path": "runs/alice-1"}, "save": "runs/alice-1.npz"}

Every key at every depth is checked before anything moves (an unknown key,
a wrong type or an out-of-range value is one :class:`~myolearn.config.ConfigError`
naming the key's path), and so is a checkpoint against the preset. The
parts are built here and run by :class:`myolearn.runtime.live.Session`.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Annotated, Any, Literal, Union

from pydantic import Field, ValidationInfo, field_validator

from ..config import ConfigError, ConfigModel, load_config
from ..papers import PAPERS, PRESETS, Preset, preset
from ..runtime.live.config import (
    ArmConfig,
    CalibrationConfig,
    CameraConfig,
    ConsoleConfig,
    CueConfig,
    InputConfig,
    LoopConfig,
    PublishConfig,
    RecordConfig,
    RewardConfig,
    SimulatedArmConfig,
    SimulatedInput,
)

__all__ = ["LiveConfig", "load_live_config", "build_session", "run_live", "PRESET_NAMES"]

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


# ---------------------------------------------------------------------------- parts
def _checkpoint_learners(cfg: LiveConfig, p: Preset) -> dict[str, Any]:
    """The preset's learners: fresh, or the checkpoint's once it is checked against the preset (same kinds,
    inputs and their ranges, actions; a mismatch names the file and what differs, before anything moves)."""
    fresh = p.learners(cfg)
    path = cfg.controller.checkpoint
    if path is None:
        return fresh
    from ..runtime.checkpoint import CheckpointError, load_compatible, read_checkpoint

    try:
        if len(fresh) == 1:  # a file of one learner fits whatever it was named
            ((name, learner),) = fresh.items()
            got = {name: load_compatible(path, learner)}
        else:
            got = load_compatible(path, fresh)
        saved = read_checkpoint(path)[0].get("extra", {}).get("coders") or {}
    except CheckpointError as e:
        raise ConfigError(f"config key 'controller.checkpoint': {e}", "controller.checkpoint") from None
    mine = json.loads(json.dumps(p.coders(cfg)))
    for name, coder in saved.items():  # a Horde does not hold its coder: the checkpoint says which it learned on
        if name in mine and coder != mine[name]:
            diff = sorted(k for k in set(coder) | set(mine[name]) if coder.get(k) != mine[name].get(k))
            raise ConfigError(
                f"config key 'controller.checkpoint': checkpoint {path}: the {name} learned over "
                f"another tile coding than the preset {p.name}'s (differing: {', '.join(diff)})",
                "controller.checkpoint",
            )
    return got


def _emg_options(emg, p: Preset, rate: float | None) -> dict[str, Any]:
    """The EMG pipeline's settings: the preset's pairs unless given; the smoothing per sample, or from a time
    constant at ``rate`` (None: the source's own rate, known once it is connected)."""
    pairs = emg.pairs if emg.pairs is not None else p.pairs
    if len(pairs) != len(p.emg):
        raise ConfigError(
            f"config key 'input.emg.pairs': the preset {p.name} reads {len(p.emg)} EMG feature(s) "
            f"({', '.join(p.emg)}), not {len(pairs)}",
            "input.emg.pairs",
        )
    out: dict[str, Any] = {
        "pairs": pairs,
        "tau": emg.tau,
        "scale": emg.scale,
        "prefilter": emg.prefilter,
        "mains": emg.mains,
    }
    if emg.time_constant:
        if rate is None:
            out["time_constant"] = emg.time_constant
        else:
            out["tau"] = 1.0 - math.exp(-1.0 / (rate * emg.time_constant))
    return out


def build_input(cfg: LiveConfig, p: Preset):
    """The source of a non-simulated input (None for the preset's simulated subject)."""
    inp = cfg.input
    if inp.kind == "simulated":
        return None
    if inp.kind == "lsl":
        from ..runtime.live.sources import LSLSource

        return LSLSource(inp.name, inp.type, timeout=inp.timeout, labels=p.emg, **_emg_options(inp.emg, p, None))
    if inp.kind == "playback":
        from ..io.rosbag import Playback, PlaybackError
        from ..runtime.live.sources import PlaybackSource

        try:
            pb = Playback(inp.path, skip_corrupt=inp.skip_corrupt)
        except (PlaybackError, FileNotFoundError) as e:
            raise ConfigError(f"config key 'input.path': {e}", "input.path") from None
        specs = {}
        for topic_, d in pb.metadata.get("streams", {}).items():
            if topic_.startswith("/source/"):
                from ..runtime.live.base import StreamSpec

                specs[topic_[len("/source/") :]] = StreamSpec(
                    d["name"], tuple(d["labels"]), tuple(d["units"]), d["kind"], d.get("description", "")
                )
        wanted = dict(inp.topics) or {name: f"/source/{name}" for name in specs}
        if not wanted and inp.emg is None:
            raise ConfigError(
                "config key 'input.topics': the recording is not a myolearn session; name the topics "
                'to play ({"emg": "/my/topic"})',
                "input.topics",
            )
        topics = list(wanted.values()) + ([inp.emg_topic] if inp.emg_topic else [])
        try:
            tracks = pb.load(topics)
        except PlaybackError as e:
            raise ConfigError(f"config key 'input.path': {e}", "input.path") from None
        missing = [t for t in topics if t not in tracks]
        if missing:
            raise ConfigError(
                f"config key 'input.topics': the recording {inp.path} has no {missing} (it has {sorted(pb.load())})",
                "input.topics",
            )
        mine = {name: tracks[t] for name, t in wanted.items()}
        raw = pipeline = None
        if inp.emg is not None:
            from ..signals.pipeline import EMGPipeline

            if not inp.emg_topic:
                raise ConfigError("config key 'input.emg_topic': needed with 'input.emg'", "input.emg_topic")
            tr = tracks[inp.emg_topic]
            rate = (len(tr.ns) - 1) / max((tr.ns[-1] - tr.ns[0]) / 1e9, 1e-9)
            raw = tr
            pipeline = EMGPipeline(tr.values.shape[1], rate, **_emg_options(inp.emg, p, rate))
        return PlaybackSource(
            mine,
            specs,
            loop=inp.loop,
            raw_emg=raw,
            pipeline=pipeline,
            emg_labels=p.emg,
            info={"recording": str(inp.path), "skipped": len(pb.skipped), "corrupt": len(getattr(pb, "corrupt", []))},
        )
    if inp.kind == "xdf":
        from ..io import RecordingError
        from ..io.rosbag import Track
        from ..io.xdf import load_xdf
        from ..runtime.live.sources import PlaybackSource
        from ..signals.pipeline import EMGPipeline

        try:
            recs = load_xdf(inp.path)
        except RecordingError as e:
            raise ConfigError(f"config key 'input.path': {e}", "input.path") from None
        emg = [n for n, r in recs.items() if str(r.metadata.get("type", "")).upper() == "EMG"]
        name = inp.stream or (emg[0] if emg else None)
        if name not in recs or recs[name].data.shape[1] == 0:
            raise ConfigError(
                f"config key 'input.stream': no EMG stream {name or ''!r} in {inp.path} (its streams: {sorted(recs)})",
                "input.stream",
            )
        rec = recs[name]
        tr = Track.from_recording(name, rec, int(round(rec.metadata["time_origin_s"] * 1e9)))
        rate = rec.rate or (len(tr.ns) - 1) / max((tr.ns[-1] - tr.ns[0]) / 1e9, 1e-9)
        pipeline = EMGPipeline(tr.values.shape[1], rate, **_emg_options(inp.emg, p, rate))
        return PlaybackSource(
            {},
            loop=inp.loop,
            raw_emg=tr,
            pipeline=pipeline,
            emg_labels=p.emg,
            info={"xdf": str(inp.path), "stream": name},
        )
    raise AssertionError(inp.kind)  # pragma: no cover - the config's union has no other kinds


def build_arm(cfg: LiveConfig, p: Preset, rate: float):
    from ..runtime.live.arms import DynamixelArm, SimulatedArm

    a = cfg.arm
    if a.kind == "simulated":
        return SimulatedArm(a.model or p.arm, dt=1.0 / rate)
    try:
        return DynamixelArm(
            a.profile,
            a.port,
            joints=a.joints,
            limits=a.limits,
            baudrate=a.baudrate,
            timeout_ms=a.timeout_ms,
            retries=a.retries,
            watchdog_ms=a.watchdog_ms,
            heartbeat_timeout_s=a.heartbeat_timeout_s,
            horizon_s=max(0.02, 1.0 / rate),  # a command runs a period (then, if the loop died, the watchdog's 80 ms)
        )
    except (ValueError, KeyError) as e:  # a joint the profile lacks, limits outside its range
        raise ConfigError(f"config key 'arm': {e}", "arm") from None


def build_session(cfg: LiveConfig, *, hooks: list | None = None, echo=print):
    """The session a configuration describes (nothing moves until :meth:`Session.run`)."""
    from ..runtime.live.hooks import MarkersHook, PublishHook, RecordHook
    from ..runtime.live.session import Session
    from .checks import check_outputs

    check_outputs(cfg)  # every output path writable, before any part is built
    p = cfg.the_preset
    rate = cfg.rate or p.rate
    learned = _checkpoint_learners(cfg, p)
    if cfg.loop.resident:
        for learner in learned.values():
            learner.make_resident()
    source = build_input(cfg, p)
    source, task, reward, controller = p.live_parts(cfg, source, learned)
    if cfg.camera is not None:
        from ..runtime.live.sources import CameraSource, MergedSource

        c = cfg.camera
        is_recording = c.path is not None and (c.path.is_dir() or c.path.suffix == ".bag")
        camera = CameraSource(
            source=c.device if c.device is not None else c.path,
            topic=c.topic if is_recording else None,
            speed=c.speed,
            loop=c.loop,
            classifier=c.calibration,
            record_frames=c.record,
            lazy=True,
        )
        source = MergedSource([source, camera])
    arm = build_arm(cfg, p, rate)
    calibration = None
    if cfg.calibration is not None:
        calibration = _calibration(cfg, source)
    from ..web.access import redact_config

    meta = {"config": redact_config(cfg.to_json()), "preset": p.name}  # the console's token is never recorded
    all_hooks = []
    if cfg.record is not None:
        cpu = cfg.loop.cpu
        others = None if cpu is None else sorted(os.sched_getaffinity(0) - {cpu}) or None
        all_hooks.append(
            RecordHook(
                cfg.record.path,
                metadata=meta,
                cpus=others,
                durable=cfg.record.durable,
                segment_seconds=cfg.record.segment_seconds,
            )
        )
    if cfg.publish is not None:
        all_hooks.append(PublishHook(cfg.publish.name, cfg.publish.type, cfg.publish.topics))
    markers = getattr(cfg.reward, "markers", None)
    if markers is not None:
        all_hooks.append(MarkersHook(markers.name, markers.type, markers.timeout))
    all_hooks += list(hooks or [])
    loop = cfg.loop
    return Session(
        source,
        arm,
        controller,
        reward,
        task,
        all_hooks,
        rate=rate,
        speed=cfg.speed,
        duration=cfg.duration,
        save=cfg.save,
        metadata=meta,
        calibration=calibration,
        echo=echo,
        loop={
            "realtime": loop.realtime,
            "cpu": loop.cpu,
            "spin": loop.spin_seconds,
            "watchdog_periods": loop.watchdog_periods,
            "stall_timeout": loop.stall_timeout,
        },
    )


def _calibration(cfg: LiveConfig, source):
    from ..runtime.live.calibration import CalibrationPhase, load_calibration

    c = cfg.calibration
    pipeline = getattr(source, "pipeline", None)
    if pipeline is None:
        raise ConfigError("config key 'calibration': the input has no raw EMG to calibrate", "calibration")
    labels = [f"channel {i + 1}" for i in range(pipeline.n_channels)]
    if c.use is not None:
        pipeline.calibration = load_calibration(c.folder / f"{c.use}.json", pipeline.n_channels)
        return None
    save = None if c.name is None else c.folder / f"{c.name}.json"
    return CalibrationPhase(pipeline, labels, c.rest_s, c.contraction_s, save=save)


def run_live(config, *, hooks: list | None = None, echo=print, overrides: dict[str, Any] | None = None):
    """Check a configuration, build its session and run it; returns the :class:`SessionResult`."""
    cfg = load_live_config(config, overrides)
    return build_session(cfg, hooks=hooks, echo=echo).run()
