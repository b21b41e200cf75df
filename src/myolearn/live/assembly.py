"""``myolearn live`` assembled: a checked :class:`~myolearn.live.config.LiveConfig` becomes a session.

:func:`build_session` builds every part and every hook in one place: the
console first (its token resolved: :mod:`.hooks`), then the learners
(fresh, or a checkpoint checked against the preset), the input
(:mod:`.inputs`), the preset's task, reward and controller (its
``live_parts``), the camera, the arm and the calibration phase, and the
recorder, LSL outlet and button box. Nothing moves until
:meth:`Session.run <myolearn.runtime.live.session.Session.run>`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, MutableMapping
from typing import Any

from ..config import ConfigError
from ..papers import Preset
from .config import PRESET_NAMES, LiveConfig, load_live_config
from .hooks import console_hook, session_hooks
from .inputs import build_input

__all__ = ["LiveConfig", "load_live_config", "build_input", "build_arm", "build_session", "run_live", "PRESET_NAMES"]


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


def build_arm(cfg: LiveConfig, p: Preset, rate: float):
    """The arm of ``cfg.arm``: simulated (the preset's model unless given, stepped every ``1 / rate`` s) or a
    Dynamixel bus (a joint the profile lacks or limits outside its range: ConfigError naming ``arm``)."""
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


def _camera(cfg: LiveConfig, source):
    """``source`` merged with the camera's classified frames (``camera``), read in a process of its own."""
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
    return MergedSource([source, camera])


def build_session(
    cfg: LiveConfig,
    *,
    token_file: str | os.PathLike | None = None,
    environ: MutableMapping[str, str] | None = None,
    hooks: Iterable = (),
    echo=print,
):
    """The session ``cfg`` describes, every part and hook built (nothing moves until :meth:`Session.run`).

    ``token_file`` and ``environ`` (default :data:`os.environ`) are where
    the console's token may come from (:func:`.hooks.console_hook`: a bad
    token file is a TokenError, no token off loopback a ConsoleError, both
    before any part is built). ``hooks`` run after the configured ones
    (recorder, LSL outlet, button box, console), in order.
    """
    from ..runtime.live.session import Session
    from ..web.access import redact_config
    from .checks import check_outputs

    check_outputs(cfg)  # every output path writable, before any part is built
    console = console_hook(cfg, token_file=token_file, environ=environ)
    p = cfg.the_preset
    rate = cfg.rate or p.rate
    learned = _checkpoint_learners(cfg, p)
    if cfg.loop.resident:
        for learner in learned.values():
            learner.make_resident()
    source = build_input(cfg, p)
    source, task, reward, controller = p.live_parts(cfg, source, learned)
    if cfg.camera is not None:
        source = _camera(cfg, source)
    arm = build_arm(cfg, p, rate)
    calibration = None if cfg.calibration is None else _calibration(cfg, source)
    meta = {"config": redact_config(cfg.to_json()), "preset": p.name}  # the console's token is never recorded
    all_hooks = session_hooks(cfg, meta) + ([console] if console is not None else []) + list(hooks or ())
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
    """The calibration phase of ``calibration`` (None when a saved one is reused: set on the pipeline here)."""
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


def run_live(
    config,
    *,
    hooks: Iterable = (),
    echo=print,
    overrides: dict[str, Any] | None = None,
    token_file: str | os.PathLike | None = None,
    environ: MutableMapping[str, str] | None = None,
):
    """Check a configuration, build its session (:func:`build_session`) and run it; the :class:`SessionResult`."""
    cfg = load_live_config(config, overrides)
    return build_session(cfg, token_file=token_file, environ=environ, hooks=hooks, echo=echo).run()
