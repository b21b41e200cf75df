"""Gymnasium environments for the papers' control tasks: :class:`SmartArmEnv` (Pilarski et al. 2011) and
:class:`WristEnv` (Pilarski, Dick and Sutton 2013).

Each class docstring has Gymnasium's sections (description, action space,
observation space, rewards, starting state, episode end, arguments, info),
with the units and ranges of every entry. The actions are in the papers'
units, not scaled to [-1, 1].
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

__all__ = ["SmartArmEnv", "WristEnv", "SMART_ARM_S_RANGE"]

#: |s1|, |s2| above this are clipped in the observation (a.u.; the sessions scale |s| to about 1)
SMART_ARM_S_RANGE = 1.5


class SmartArmEnv(gym.Env):
    """The 2011 task: move the Smart Arm's elbow and wrist flexion to the cued targets from two EMG signals.

    ## Description

    A simulated subject performs the paper's activities (reach, relax,
    retract, a new one every 10 s) in a recorded session
    (:func:`~myolearn.control.session_2011`); its EMG gives two signals s1
    and s2 (differences of rectified, smoothed channel pairs). The agent
    commands the velocities of two joints of the simulated AX-12 Smart Arm
    (:class:`~myolearn.arms.SmartArm`; its other joints stay still). One
    step is 5 ms (the session's rate, 200 Hz); the session is cycled.

    ## Action Space

    ``Box(-1023, 1023, (2,), float32)``, AX-12 speed units (0.111 rpm, 0.01162
    rad/s, per unit), rounded and cropped into the range as the servo takes
    them:

    | Num | Action                       | Min   | Max  | Unit           |
    |-----|------------------------------|-------|------|----------------|
    | 0   | elbow velocity               | -1023 | 1023 | AX-12 speed unit |
    | 1   | wrist flexion velocity       | -1023 | 1023 | AX-12 speed unit |

    ## Observation Space

    ``Box((4,), float32)``, the joints in the action's order:

    | Num | Observation                  | Min    | Max   | Unit |
    |-----|------------------------------|--------|-------|------|
    | 0   | elbow angle                  | -1.745 | 1.745 | rad  |
    | 1   | wrist flexion angle          | -1.745 | 1.745 | rad  |
    | 2   | s1, EMG signal (clipped)     | -1.5   | 1.5   | a.u. |
    | 3   | s2, EMG signal (clipped)     | -1.5   | 1.5   | a.u. |

    ## Rewards

    ``reward="goal"``: +1 when both joints are within 0.1 rad of their
    targets after the step, else -0.5
    (:class:`~myolearn.control.GoalReward`). ``reward="human"``: the
    simulated trainer's presses (+/-0.5, :class:`SimulatedTrainer`) through
    the paper's trace ``r <- reward_trace_decay r + r_h``
    (:class:`~myolearn.control.HumanRewardTrace`).

    ## Starting State

    The arm at rest (every joint at 0 rad, the hand half open), at a row of
    the session drawn uniformly from ``reset``'s ``seed``; a new simulated
    trainer seeded from it.

    ## Episode End

    Never terminates; truncated after ``episode_steps`` steps.

    ## Arguments

    ``session`` (a :func:`~myolearn.control.session_2011` recording; default:
    ``session_seconds`` s of seed 0), ``reward`` (``"goal"`` or
    ``"human"``), ``reward_trace_decay`` (the human reward's trace, per step, in [0, 1)), ``episode_steps``.

    ## Info

    ``info["targets"]``: the (elbow, wrist flexion) targets in rad, of the
    step's new row.

    Bad input: an action that is not two finite numbers raises ValueError.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        session=None,
        reward: str = "goal",
        reward_trace_decay: float = 0.01,
        episode_steps: int = 20_000,
        session_seconds: float = 120.0,
    ) -> None:
        if reward not in ("goal", "human"):
            raise ValueError(f"reward must be 'goal' or 'human', got {reward!r}")
        if not 0.0 <= reward_trace_decay < 1.0:
            raise ValueError(f"reward_trace_decay must be in [0, 1), got {reward_trace_decay!r}")
        self.session = session if session is not None else session_2011(session_seconds, seed=0)
        self.reward_kind, self.reward_trace_decay, self.episode_steps = reward, reward_trace_decay, int(episode_steps)
        self.arm = SmartArm(dt=1.0 / self.session.rate)
        lim = self.arm.limits
        #: the arm's indices of the controlled joints, in the action's and the observation's order
        self.joints = (self.arm.index("elbow"), self.arm.index("wrist_flexion"))
        self.i_elbow, self.i_wrist = self.joints
        s = SMART_ARM_S_RANGE
        lo = np.array([lim[self.i_elbow, 0], lim[self.i_wrist, 0], -s, -s], dtype=np.float32)
        hi = np.array([lim[self.i_elbow, 1], lim[self.i_wrist, 1], s, s], dtype=np.float32)
        self.observation_space = spaces.Box(lo, hi, dtype=np.float32)
        self.action_space = spaces.Box(-1023.0, 1023.0, shape=(2,), dtype=np.float32)  # (elbow, wrist)
        self._goal = GoalReward()
        self._s = self.session.data[:, [self.session.index("s1"), self.session.index("s2")]]
        self._tg = self.session.data[:, [self.session.index("elbow_target"), self.session.index("wrist_target")]]

    def _obs(self) -> np.ndarray:
        p = self.arm.servo.position
        s = np.clip(self._s[self._k], -SMART_ARM_S_RANGE, SMART_ARM_S_RANGE)
        return np.array([p[self.i_elbow], p[self.i_wrist], s[0], s[1]], dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start at a random row of the session with the arm at rest (see the class docstring)."""
        super().reset(seed=seed)
        self._k = int(self.np_random.integers(0, len(self._s)))
        self._t = 0
        self.arm.reset()
        self.trainer = SimulatedTrainer(dt=self.arm.dt, seed=int(self.np_random.integers(2**31)))
        self.trace = HumanRewardTrace(self.reward_trace_decay)
        return self._obs(), {"targets": self._tg[self._k].copy()}

    def step(self, action):
        """Command (elbow, wrist flexion) in AX-12 speed units for 5 ms; returns Gymnasium's 5-tuple."""
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (2,) or not np.isfinite(a).all():
            raise ValueError(f"action must be 2 finite numbers (elbow, wrist), got {action!r}")
        self.arm.command_joints(self.joints, a)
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
    """The 2013 task: move the wrist of the 2013 arm to the target that the user's elbow and hand imply.

    ## Description

    A simulated user (:class:`~myolearn.control.Subject2013`) is cued to a
    new elbow and hand pose every 5-15 s and moves the elbow and hand of the
    simulated three-joint arm (:class:`~myolearn.arms.ThreeJointArm`) by
    proportional myoelectric control; the agent moves the wrist. The wrist
    target is a function of the elbow and hand
    (:class:`~myolearn.control.WristTarget`). One step is ``dt`` (1/30 s).
    :meth:`user_step` is the user's half of a step alone (the replication
    simulates the user once and runs every controller through that stream).

    ## Action Space

    ``Box(-3, 3, (1,), float32)``, clipped into the range:

    | Num | Action                       | Min | Max | Unit  |
    |-----|------------------------------|-----|-----|-------|
    | 0   | wrist velocity               | -3  | 3   | rad/s |

    ## Observation Space

    ``Box((7,), float32)``, the arm's joints in its order (elbow, hand,
    wrist), each entry clipped into its range:

    | Num | Observation                         | Min   | Max   | Unit            |
    |-----|-------------------------------------|-------|-------|-----------------|
    | 0   | elbow angle (flexion)               | 0.035 | 1.545 | rad             |
    | 1   | hand opening                        | 0     | 1     | fraction (1: open) |
    | 2   | wrist angle                         | -1.824 | 1.824 | rad            |
    | 3   | elbow velocity                      | -2    | 2     | rad/s           |
    | 4   | hand velocity                       | -1    | 1     | 1/s             |
    | 5   | ch1 - ch2, normalised MAV difference | -1   | 1     | a.u.            |
    | 6   | ch3 - ch4, normalised MAV difference | -1   | 1     | a.u.            |

    ## Rewards

    ``-|wrist target - wrist|`` (rad) after the step
    (:class:`~myolearn.control.ErrorReward`).

    ## Starting State

    The arm at rest (elbow 0.035 rad, hand open, wrist 0), the user seeded
    from ``reset``'s ``seed``.

    ## Episode End

    Never terminates; truncated after ``episode_steps`` steps.

    ## Arguments

    ``dt`` (s per step), ``episode_steps``, ``emg`` (the user's EMG source:
    None for synthetic EMG, or a :class:`~myolearn.control.SplicedEMG`),
    ``subject_kwargs`` (passed to :class:`~myolearn.control.Subject2013`).

    ## Info

    ``info["wrist_target"]`` (rad), ``info["cue"]`` (the user's cued pose),
    and after a step ``info["new_cue"]`` (True when the cue changed).

    Bad input: an action that is not one finite number raises ValueError.
    """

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
        self._d = np.zeros(2)

    @property
    def emg_diff(self) -> np.ndarray:
        """The user's last (ch1 - ch2, ch3 - ch4): normalised MAV differences in [-1, 1] (a copy)."""
        return self._d.copy()

    def _obs(self) -> np.ndarray:
        p, v = self.arm.servo.position, self.arm.servo.velocity
        o = np.array([p[0], p[1], p[2], v[0], v[1], self._d[0], self._d[1]], dtype=np.float32)
        return np.clip(o, self.observation_space.low, self.observation_space.high)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """A new user (seeded from ``seed``) and the arm at rest (see the class docstring)."""
        super().reset(seed=seed)
        s = int(self.np_random.integers(2**31))
        self.subject = Subject2013(self.dt, emg=self._emg, seed=s, **self._subject_kwargs)
        self.arm.reset()
        self.target = WristTarget()
        self._d = np.zeros(2)
        self._t = 0
        return self._obs(), {"wrist_target": self.target.value, "cue": self.subject.cue}

    def user_step(self) -> tuple[np.ndarray, Any]:
        """The user's part of a step: its EMG -> (elbow rad/s, hand 1/s) velocities, and its step's state.

        Updates :attr:`emg_diff`; moves nothing (the caller steps the arm).
        """
        p = self.arm.servo.position
        st = self.subject.step(p[0], p[1])
        mav = np.abs(st.emg).mean(axis=0) / MAV_SCALE
        self._d = np.clip([mav[0] - mav[1], mav[2] - mav[3]], -1.0, 1.0)
        return np.array([self.subject.control(self._d[0]), self.subject.hand_control(self._d[1])]), st

    def step(self, action):
        """Command the wrist (rad/s, clipped to +-3) for ``dt`` while the user moves; Gymnasium's 5-tuple."""
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (1,) or not np.isfinite(a).all():
            raise ValueError(f"action must be one finite wrist velocity, got {action!r}")
        v_user, st = self.user_step()
        self.arm.step([v_user[0], v_user[1], float(np.clip(a[0], self.action_space.low[0], self.action_space.high[0]))])
        p = self.arm.servo.position
        wt = self.target(p[0], p[1])
        r = self._err(p[2], wt)
        self._t += 1
        return (
            self._obs(),
            float(r),
            False,
            self._t >= self.episode_steps,
            {"wrist_target": wt, "cue": st.cue, "new_cue": st.new_cue},
        )
