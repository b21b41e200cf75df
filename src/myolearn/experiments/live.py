"""``myolearn live``: a learner on a person (or a recording) and an arm, at a fixed rate.

A JSON configuration composes the parts::

    {
      "rate": 200,                        # Hz (30-1000)
      "duration": 60,                     # s; omit to run until Ctrl-C / SIGTERM
      "input": {"kind": "simulated", "seed": 0}
             | {"kind": "playback", "path": "runs/session", "topic": "/emg"}
             | {"kind": "lsl", "type": "EMG", "pairs": [[0, 1], [2, 3]], "tau": 0.05},
      "arm": {"kind": "simulated"}
           | {"kind": "dynamixel", "port": "/dev/ttyUSB0", "protocol": 1, "ids": [2, 4],
              "limits": [[300, 700], [200, 800]]},
      "learner": {"checkpoint": "ac.npz", "learn": true},   # the 2011 actor-critic; checkpoint optional
      "record": "runs/live-session",      # optional: rosbag2/MCAP recording of every stream
      "save": "ac.npz",                   # optional: checkpoint written when the run ends
      "publish": "myolearn",              # optional: an LSL stream of the commands and reward each step
      "watchdog_periods": 3, "stall_timeout": 0.5,
      "realtime": false,                  # true: the loop under SCHED_FIFO where permitted (else a warning)
      "cpu": 1,                           # optional: pin the loop to this CPU, the recorder's writer to the others
      "spin": true                        # optional: busy-wait for deadlines (true: never sleep; a number: the
                                          # last seconds before each); for virtual machines, with "cpu"
    }

The 2011 actor-critic moves two joints (elbow and wrist flexion) from
``(joint a, joint b, s1, s2)``: ``s1, s2`` are the input's two differential
EMG signals. The simulated input (a 2011 session) and recordings that carry
``/targets`` give the goal reward and learning; an LSL input has no targets,
so the learner acts with what it learned (``learn`` is ignored).

Every key is checked before anything moves; a wrong one raises
:class:`ConfigError` naming it. Ctrl-C, SIGTERM or the watchdog stop the run
safely: zero velocity, torque off, the checkpoint saved, the recording closed.
A recorder that fails (its writer gone, the disk full) stops the run the
same way, with its error: a session is not continued unrecorded.
"""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["ConfigError", "load_config", "run_live"]

_KEYS = {"rate", "duration", "input", "arm", "learner", "record", "save", "publish", "watchdog_periods",
         "stall_timeout", "realtime", "cpu", "spin"}


class ConfigError(ValueError):
    """A live configuration that cannot run: names the key."""


def _need(cfg: dict, key: str, where: str, types, default=None, required=False):
    """``cfg[key]``, checked to be of ``types`` (a bool is never taken for a number)."""
    full = f"{where}.{key}" if where else key
    if key not in cfg:
        if required:
            raise ConfigError(f"config key {full!r} is missing")
        return default
    v = cfg[key]
    types = types if isinstance(types, tuple) else (types,)
    if not isinstance(v, types) or (isinstance(v, bool) and bool not in types):
        names = " or ".join(t.__name__ for t in types)
        raise ConfigError(f"config key {full!r} must be {names}, got {v!r}")
    return v


def _spin_seconds(v: bool | int | float) -> float:
    """The loop's ``spin`` from the config key: true never sleeps, false sleeps, a number is seconds."""
    return float("inf") if v is True else 0.0 if v is False else float(v)


def load_config(source: str | Path | dict) -> dict[str, Any]:
    """Read and validate a configuration (a file or a dict); returns it with defaults filled in."""
    if isinstance(source, dict):
        cfg = dict(source)
    else:
        p = Path(source)
        if not p.exists():
            raise ConfigError(f"{p}: no such configuration file")
        try:
            cfg = json.loads(p.read_text())
        except json.JSONDecodeError as e:
            raise ConfigError(f"{p}: not valid JSON ({e})") from e
    if not isinstance(cfg, dict):
        raise ConfigError("the configuration must be a JSON object")
    unknown = sorted(set(cfg) - _KEYS)
    if unknown:
        raise ConfigError(f"unknown config key(s) {unknown}; known: {sorted(_KEYS)}")
    rate = _need(cfg, "rate", "", (int, float), 200)
    if not 30 <= rate <= 1000:
        raise ConfigError(f"config key 'rate' must be between 30 and 1000 Hz, got {rate}")
    realtime = _need(cfg, "realtime", "", bool, False)
    spin = _spin_seconds(_need(cfg, "spin", "", (bool, int, float), False))
    if not spin >= 0:
        raise ConfigError(f"config key 'spin' must be true, false or seconds >= 0, got {cfg['spin']!r}")
    if realtime and spin >= 1.0 / rate:
        raise ConfigError("config keys 'realtime' and 'spin': the kernel stops a SCHED_FIFO loop that never sleeps "
                          "for 50 ms of every second; spin with \"realtime\": false, or for part of the period")
    cpu = _need(cfg, "cpu", "", int, None)
    if cpu is not None:
        avail = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
        if cpu not in avail:
            raise ConfigError(f"config key 'cpu' must be one of the CPUs available here {avail}, got {cpu}")
    dur = _need(cfg, "duration", "", (int, float), None)
    if dur is not None and dur <= 0:
        raise ConfigError(f"config key 'duration' must be > 0 s, got {dur}")
    inp = _need(cfg, "input", "", dict, {"kind": "simulated"})
    kind = _need(inp, "kind", "input", str, required=True)
    if kind == "simulated":
        _need(inp, "seed", "input", int, 0)
    elif kind == "playback":
        path = Path(_need(inp, "path", "input", str, required=True))
        if not path.exists():
            raise ConfigError(f"config key 'input.path': no recording at {path}")
        _need(inp, "topic", "input", str, "/emg")
    elif kind == "lsl":
        if ("name" in inp) == ("type" in inp):
            raise ConfigError("config key 'input': give exactly one of 'name' and 'type' for an LSL stream")
        pairs = _need(inp, "pairs", "input", list, [[0, 1], [2, 3]])
        if len(pairs) != 2 or not all(isinstance(q, list) and len(q) == 2 for q in pairs):
            raise ConfigError(f"config key 'input.pairs' must be two [agonist, antagonist] channel pairs, got {pairs}")
        tau = _need(inp, "tau", "input", (int, float), 0.05)
        if not 0 < tau <= 1:
            raise ConfigError(f"config key 'input.tau' must be in (0, 1], got {tau}")
    else:
        raise ConfigError(f"config key 'input.kind' must be 'simulated', 'playback' or 'lsl', got {kind!r}")
    arm = _need(cfg, "arm", "", dict, {"kind": "simulated"})
    akind = _need(arm, "kind", "arm", str, required=True)
    if akind == "dynamixel":
        _need(arm, "port", "arm", str, required=True)
        proto = _need(arm, "protocol", "arm", (int, float), required=True)
        if proto not in (1, 2):
            raise ConfigError(f"config key 'arm.protocol' must be 1 or 2, got {proto}")
        ids = _need(arm, "ids", "arm", list, required=True)
        if len(ids) != 2 or not all(isinstance(i, int) for i in ids):
            raise ConfigError(f"config key 'arm.ids' must list the two servo ids (elbow, wrist), got {ids}")
        lim = _need(arm, "limits", "arm", list, None)
        if lim is not None and (len(lim) != 2 or not all(isinstance(q, list) and len(q) == 2 for q in lim)):
            raise ConfigError(f"config key 'arm.limits' must be two [low, high] pairs in counts, got {lim}")
    elif akind != "simulated":
        raise ConfigError(f"config key 'arm.kind' must be 'simulated' or 'dynamixel', got {akind!r}")
    lrn = _need(cfg, "learner", "", dict, {})
    ck = _need(lrn, "checkpoint", "learner", str, None)
    if ck is not None and not Path(ck).exists():
        raise ConfigError(f"config key 'learner.checkpoint': no file {ck}")
    _need(lrn, "learn", "learner", bool, True)
    _need(cfg, "record", "", str, None)
    _need(cfg, "save", "", str, None)
    _need(cfg, "publish", "", str, None)
    wd = _need(cfg, "watchdog_periods", "", (int, float), 3)
    if wd <= 0:
        raise ConfigError(f"config key 'watchdog_periods' must be > 0, got {wd}")
    st = _need(cfg, "stall_timeout", "", (int, float), 0.5)
    if st <= 0:
        raise ConfigError(f"config key 'stall_timeout' must be > 0 s, got {st}")
    return cfg


# ---------------------------------------------------------------------------- inputs
class _SimulatedInput:
    """A 2011 session, one row per step (s1, s2 and the targets)."""

    def __init__(self, rate: float, seed: int) -> None:
        from ..control import session_2011

        s = session_2011(120.0, dt=1.0 / rate, seed=seed)
        self.s = s.data[:, [s.index("s1"), s.index("s2")]]
        self.targets = s.data[:, [s.index("elbow_target"), s.index("wrist_target")]]
        self.k = -1

    def next(self):
        self.k = (self.k + 1) % len(self.s)
        return self.s[self.k], self.targets[self.k]


class _PlaybackInput:
    def __init__(self, path: str, topic: str) -> None:
        from ..io.bag import Playback

        rows = {"/targets": [], topic: []}
        for m in Playback(path, topics=[topic, "/targets"]):
            rows[m.topic].append(m.data)
        if not rows[topic]:
            raise ConfigError(f"config key 'input.topic': the recording has no {topic!r} messages")
        self.s = np.array(rows[topic])[:, :2]
        self.targets = np.array(rows["/targets"]) if len(rows["/targets"]) == len(self.s) else None
        self.k = -1

    def next(self):
        self.k = (self.k + 1) % len(self.s)
        return self.s[self.k], None if self.targets is None else self.targets[self.k]


class _LSLInput:
    def __init__(self, inp: dict, loop) -> None:
        from ..io.lsl import LSLInput
        from ..signals import Smoother

        self.lsl = LSLInput(name=inp.get("name"), type=inp.get("type"), timeout=5.0)
        self.pairs = inp.get("pairs", [[0, 1], [2, 3]])
        self.smooth = Smoother(self.lsl.n_channels, tau=inp.get("tau", 0.05))
        self.loop = loop
        self.s = np.zeros(2)

    def next(self):
        x, _ = self.lsl.pull(timeout=0.0)
        if len(x):
            sm = self.smooth(x)[-1]
            self.s = np.array([sm[a] - sm[b] for a, b in self.pairs])
            self.loop.feed()
        return self.s, None


# ---------------------------------------------------------------------------- arms
class _SimArm:
    def __init__(self, rate: float) -> None:
        from ..arms import SmartArm

        self.arm = SmartArm(dt=1.0 / rate)
        self.j = [self.arm.index("elbow"), self.arm.index("wrist_flexion")]

    def angles(self) -> np.ndarray:
        return self.arm.servo.position[self.j]

    def command(self, units) -> None:
        u = np.zeros(5)
        u[self.j[0]], u[self.j[1]] = units
        self.arm.command(u)

    def close(self) -> None:
        self.command([0.0, 0.0])


class _DxlArm:
    """AX-12 units (the 2011 actions) straight to the servos; positions read back as rad."""

    def __init__(self, cfg: dict) -> None:
        from ..arms.dynamixel import DynamixelBus

        self.bus = DynamixelBus(cfg["port"], float(cfg["protocol"]), cfg["ids"], limits=cfg.get("limits")).open()
        self.scale = (300 / 1024 if cfg["protocol"] == 1 else 360 / 4096) * np.pi / 180
        self.centre = 512 if cfg["protocol"] == 1 else 2048

    def angles(self) -> np.ndarray:
        return (self.bus.read_positions() - self.centre) * self.scale

    def command(self, units) -> None:
        self.bus.write_velocities(units)

    def close(self) -> None:
        try:
            self.bus.write_velocities([0, 0])
        finally:
            self.bus.close()


# ---------------------------------------------------------------------------- the run
def run_live(config: str | Path | dict, echo=print) -> dict[str, Any]:
    """Run a live session (see the module docstring); returns the loop statistics and what was saved."""
    from ..control import GoalReward
    from ..features import TileCoder, Tiling
    from ..io.bag import Recorder
    from ..runtime import FixedRateLoop, load_checkpoint, save_checkpoint
    from .pilarski2011 import Config2011, Task2011, make_learner, simulated_session

    cfg = load_config(config)  # everything checked before anything moves
    rate = float(cfg.get("rate", 200))
    inp_cfg = cfg.get("input", {"kind": "simulated"})
    lrn_cfg = cfg.get("learner", {})
    if lrn_cfg.get("checkpoint"):
        ac = load_checkpoint(lrn_cfg["checkpoint"])
    else:
        limits = Task2011(simulated_session(1.0, 0)).ranges
        tiles = TileCoder(limits, [Tiling((0, 1, 2, 3), n, 25) for n in (5, 8, 12, 20)])
        ac = make_learner(Config2011(), tiles, seed=int(inp_cfg.get("seed", 0)))
    loop = FixedRateLoop(rate, lambda k: None, watchdog_periods=float(cfg.get("watchdog_periods", 3)),
                         stall_timeout=float(cfg.get("stall_timeout", 0.5)) if inp_cfg["kind"] == "lsl" else None,
                         realtime=bool(cfg.get("realtime", False)), cpu=cfg.get("cpu"),
                         spin=_spin_seconds(cfg.get("spin", False)))
    if inp_cfg["kind"] == "simulated":
        source = _SimulatedInput(rate, int(inp_cfg.get("seed", 0)))
    elif inp_cfg["kind"] == "playback":
        source = _PlaybackInput(inp_cfg["path"], inp_cfg.get("topic", "/emg"))
    else:
        source = _LSLInput(inp_cfg, loop)
    arm = _DxlArm(cfg["arm"]) if cfg.get("arm", {}).get("kind") == "dynamixel" else _SimArm(rate)
    rec = None
    if cfg.get("record"):
        others = None if cfg.get("cpu") is None else sorted(os.sched_getaffinity(0) - {cfg["cpu"]}) or None
        rec = Recorder(cfg["record"], metadata={"config": cfg, "learner": ac.params(), "rate_hz": rate},
                       background="process", writer_cpus=others)
        rec.add_stream("/emg", "array", labels=["s1", "s2"])
        rec.add_stream("/targets", "array", labels=["elbow", "wrist_flexion"])
        rec.add_stream("/arm/joint_states", "joint_state")
        rec.add_stream("/command", "array", labels=["elbow", "wrist_flexion"])
        rec.add_stream("/reward", "array", labels=["reward"])
        rec.add_stream("/events", "event")
    out = None
    if cfg.get("publish"):
        from ..io.lsl import LSLOutput

        out = LSLOutput(cfg["publish"], "Control", ["command_elbow", "command_wrist", "reward"], rate=rate)
    goal = GoalReward()
    state: dict[str, Any] = {"a": None, "reward_sum": 0.0}
    clock0 = time.monotonic()  # reset once warm

    def obs(s):
        q = arm.angles()
        return np.array([q[0], q[1], s[0], s[1]])

    def step(k: int):
        s, tg = source.next()
        o = obs(s)
        if state["a"] is None:
            ac.learning = bool(lrn_cfg.get("learn", True)) and tg is not None
            state["a"] = ac.start(o)
            r = 0.0
        else:
            r = goal(o[:2], tg) if tg is not None else 0.0
            state["reward_sum"] += r
            state["a"] = ac.step(r, o)
            if rec:
                rec.array("/reward", time.monotonic() - clock0, [r])
        arm.command(state["a"])
        if out is not None:
            out.push([state["a"][0], state["a"][1], r if k else 0.0])
        if rec:
            t = time.monotonic() - clock0
            rec.array("/emg", t, s)
            if tg is not None:
                rec.array("/targets", t, tg)
            rec.joint_state("/arm/joint_states", t, ["elbow", "wrist_flexion"], o[:2])
            rec.array("/command", t, state["a"])

    def stop_motion(reason: str) -> None:
        arm.command([0.0, 0.0])
        if rec:
            rec.event("/events", time.monotonic() - clock0, f"watchdog: {reason}")

    # warm up before the clock starts: compiled kernels (shared by every learner of these types), the
    # recorder's type store and first segment, the arm's first read
    from ..learn import ActorCritic

    warm = ActorCritic(TileCoder([(0.0, 1.0)] * 4, [Tiling((0, 1, 2, 3), 2, 1)]), 2, alpha_v=0.1, alpha_mu=0.1,
                       gamma=0.9, lambda_v=0.5, lambda_w=0.5)
    warm.start(np.zeros(4))
    warm.step(0.0, np.zeros(4))
    if rec:
        rec.event("/events", 0.0, "started")
        rec.flush()  # the writer has opened its first segment
    arm.angles()
    clock0 = time.monotonic()
    loop.step, loop.on_stop = step, stop_motion
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    for s in previous:
        signal.signal(s, lambda *_: loop.stop())
    saved = None
    try:
        stats = loop.run(duration=cfg.get("duration"))
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        try:
            arm.close()  # zero velocity, torque off
        finally:
            try:
                if rec:
                    try:
                        rec.array("/command", time.monotonic() - clock0, [0.0, 0.0])
                        rec.event("/events", time.monotonic() - clock0, "stopped")
                    finally:
                        rec.close()  # a failed recorder (disk full) stops the run but not the saving
            finally:
                if cfg.get("save"):
                    saved = str(save_checkpoint(cfg["save"], ac, extra={"config": cfg}))
    summary = stats.summary()
    summary.update({"saved": saved, "record": cfg.get("record"), "reward_sum": state["reward_sum"]})
    echo(json.dumps(summary, indent=2, default=str))
    return summary
