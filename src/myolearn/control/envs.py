"""Gymnasium environments for the papers' control tasks.

* :class:`SmartArmEnv` (Pilarski et al. 2011): the actor-critic moves the
  simulated AX-12 Smart Arm's elbow and wrist (actions in AX-12 speed units,
  [-1023, 1023]) to track the reach/relax/retract targets of a 2011 session;
  observation ``(wrist, elbow, s1, s2)``; reward the goal reward, or the
  simulated trainer's presses through the decaying trace (``reward="human"``).
  One step is 5 ms.
* :class:`WristEnv` (Pilarski, Dick and Sutton 2013): the virtual user moves
  the elbow and hand by proportional myoelectric control; the agent moves
  the wrist (rad/s); observation ``(elbow, hand, wrist, elbow velocity,
  hand velocity, ch1 - ch2, ch3 - ch4)``; reward ``-|wrist target - wrist|``.
  One step is 1/30 s. ``info["wrist_target"]`` is the target.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..arms import SmartArm, ThreeJointArm
from .rewards import ErrorReward, GoalReward, HumanRewardTrace
from .subject import MAV_SCALE, Subject2013, session_2011
from .targets import WristTarget
from .trainer import SimulatedTrainer

__all__ = ["SmartArmEnv", "WristEnv"]


class SmartArmEnv(gym.Env):
    """The 2011 task (see the module docstring). ``session`` is a recording from :func:`session_2011`."""

    metadata = {"render_modes": []}

    def __init__(self, session=None, reward: str = "goal", trace_decay: float = 0.01, episode_steps: int = 20_000,
                 session_seconds: float = 120.0) -> None:
        if reward not in ("goal", "human"):
            raise ValueError(f"reward must be 'goal' or 'human', got {reward!r}")
        self.session = session if session is not None else session_2011(session_seconds, seed=0)
        self.reward_kind, self.trace_decay, self.episode_steps = reward, trace_decay, int(episode_steps)
        self.arm = SmartArm(dt=1.0 / self.session.rate)
        lim = self.arm.limits
        self.i_elbow, self.i_wrist = self.arm.index("elbow"), self.arm.index("wrist_flexion")
        lo = np.array([lim[self.i_wrist, 0], lim[self.i_elbow, 0], -1.5, -1.5], dtype=np.float32)
        hi = np.array([lim[self.i_wrist, 1], lim[self.i_elbow, 1], 1.5, 1.5], dtype=np.float32)
        self.observation_space = spaces.Box(lo, hi, dtype=np.float32)
        self.action_space = spaces.Box(-1023.0, 1023.0, shape=(2,), dtype=np.float32)  # (elbow, wrist)
        self._goal = GoalReward()
        self._s = self.session.data[:, [self.session.index("s1"), self.session.index("s2")]]
        self._tg = self.session.data[:, [self.session.index("elbow_target"), self.session.index("wrist_target")]]

    def _obs(self) -> np.ndarray:
        p = self.arm.servo.position
        s = np.clip(self._s[self._k], -1.5, 1.5)
        return np.array([p[self.i_wrist], p[self.i_elbow], s[0], s[1]], dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        start = int(self.np_random.integers(0, len(self._s)))
        self._k = start
        self._t = 0
        self.arm.reset()
        self.trainer = SimulatedTrainer(dt=self.arm.dt, seed=int(self.np_random.integers(2**31)))
        self.trace = HumanRewardTrace(self.trace_decay)
        return self._obs(), {"targets": self._tg[self._k].copy()}

    def step(self, action):
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (2,) or not np.isfinite(a).all():
            raise ValueError(f"action must be 2 finite numbers (elbow, wrist), got {action!r}")
        self.arm.command_joints((self.i_elbow, self.i_wrist), a)
        self._k = (self._k + 1) % len(self._s)
        self._t += 1
        p = self.arm.servo.position
        ang = np.array([p[self.i_elbow], p[self.i_wrist]])
        tg = self._tg[self._k]
        if self.reward_kind == "goal":
            r = self._goal(ang, tg)
        else:
            r = self.trace(self.trainer(ang, tg))
        return self._obs(), float(r), False, self._t >= self.episode_steps, {"targets": tg.copy()}


class WristEnv(gym.Env):
    """The 2013 task (see the module docstring)."""

    metadata = {"render_modes": []}

    def __init__(self, dt: float = 1 / 30, episode_steps: int = 30 * 60, emg=None, subject_kwargs=None) -> None:
        self.dt, self.episode_steps = float(dt), int(episode_steps)
        self._emg, self._subject_kwargs = emg, dict(subject_kwargs or {})
        self.arm = ThreeJointArm(dt=self.dt)
        lim = self.arm.limits
        vmax = self.arm.servo.vmax
        lo = np.array([lim[0, 0], lim[1, 0], lim[2, 0], -vmax[0], -vmax[1], -1.0, -1.0], dtype=np.float32)
        hi = np.array([lim[0, 1], lim[1, 1], lim[2, 1], vmax[0], vmax[1], 1.0, 1.0], dtype=np.float32)
        self.observation_space = spaces.Box(lo, hi, dtype=np.float32)
        self.action_space = spaces.Box(-float(vmax[2]), float(vmax[2]), shape=(1,), dtype=np.float32)
        self._err = ErrorReward()

    def _obs(self) -> np.ndarray:
        p, v = self.arm.servo.position, self.arm.servo.velocity
        o = np.array([p[0], p[1], p[2], v[0], v[1], self._d[0], self._d[1]], dtype=np.float32)
        return np.clip(o, self.observation_space.low, self.observation_space.high)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        s = int(self.np_random.integers(2**31))
        self.subject = Subject2013(self.dt, emg=self._emg, seed=s, **self._subject_kwargs)
        self.arm.reset()
        self.target = WristTarget()
        self._d = np.zeros(2)
        self._t = 0
        return self._obs(), {"wrist_target": self.target.value, "cue": self.subject.cue}

    def user_step(self) -> tuple[np.ndarray, Any]:
        """The user's part of a step: EMG -> elbow and hand velocities (rad/s, unit/s)."""
        p = self.arm.servo.position
        st = self.subject.step(p[0], p[1])
        mav = np.abs(st.emg).mean(axis=0) / MAV_SCALE
        self._d = np.clip([mav[0] - mav[1], mav[2] - mav[3]], -1.0, 1.0)
        return np.array([self.subject.control(self._d[0]), self.subject.hand_control(self._d[1])]), st

    def step(self, action):
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (1,) or not np.isfinite(a).all():
            raise ValueError(f"action must be one finite wrist velocity, got {action!r}")
        v_user, st = self.user_step()
        self.arm.step([v_user[0], v_user[1], float(np.clip(a[0], self.action_space.low[0],
                                                         self.action_space.high[0]))])
        p = self.arm.servo.position
        wt = self.target(p[0], p[1])
        r = self._err(p[2], wt)
        self._t += 1
        return self._obs(), float(r), False, self._t >= self.episode_steps, {
            "wrist_target": wt, "cue": st.cue, "new_cue": st.new_cue}
