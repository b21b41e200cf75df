"""The 2013 paper's wrist controllers, run over a user stream in one compiled loop.

The wrist is the joint the user cannot move. Each step (1/30 s) a
controller chooses the wrist velocity; a simulated wrist actuator (the
2013 arm's wrist: one-step transport delay, 0.05 s lag, 3 rad/s, +-1.824 rad,
moved by the arms' own compiled servo step, :func:`~myolearn.arms.servo.servo_update`)
moves; the reward is ``-|target - wrist|`` at the new step.

Controllers (Sec. II-C):

* **direct**: ``v = clip(gain (goal - wrist), +-v_max)`` towards a goal signal:
  the wrist target itself (Direct W-Reactive) or the normalised prediction
  of it, ``P_w* (1 - gamma_p)`` (Direct W-Predictive). ``gain`` = 10/s moves
  "as quickly as possible" without chattering.
* **actor-critic**: an :class:`~myolearn.learn.ActorCritic` whose
  observation is a row of a precomputed input matrix with the wrist angle
  written into one column (the only input that depends on the controller).

Because the user's elbow and hand do not depend on the wrist, the user's
stream (joint angles, EMG differences, wrist target, predictions) can be
computed first and every controller run through it: online, one pass with
learning; offline, several passes.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ...arms.servo import servo_update
from ...learn.actor_critic import ActorCritic, ac_parts, ac_step_core

__all__ = ["WristActuator", "run_wrist"]


class WristActuator:
    """The simulated wrist actuator's constants (the 2013 arm's wrist joint by default)."""

    def __init__(
        self,
        dt: float = 1 / 30,
        delay: float = 1 / 30,
        tau: float = 0.05,
        v_max: float = 3.0,
        low: float = -1.824,
        high: float = 1.824,
        gain: float = 10.0,
    ) -> None:
        self.dt, self.v_max, self.low, self.high, self.gain = float(dt), float(v_max), float(low), float(high), gain
        self.delay_steps = int(round(delay / dt))
        self.k = 1.0 - np.exp(-dt / tau) if tau > 0 else 1.0


@njit(cache=True)
def _wrist_loop(
    O,
    w_col,
    target,
    goal,
    mode,
    learn,
    p,
    start,
    k,
    v_max,
    low,
    high,
    dt,
    gain,
    state,
    queue,
    out_theta,
    out_reward,
    out_cmd,
):
    """Steps ``start..T-1``; ``state = [theta, velocity, last reward, queue head]`` and the
    command delay line ``queue`` persist across calls, so a stopped run resumes exactly."""
    T = O.shape[0]
    L = queue.shape[0]
    delay_steps = L - 1
    theta, vel, r, head = state[0], state[1], state[2], int(state[3])
    obs = np.empty(O.shape[1])
    tc, la, sc = ac_parts(p)  # once (p is rebuilt, and this loop called again, after a status)
    a_out = la.a_out
    for t in range(start, T):
        if mode[t] == 1:
            for j in range(O.shape[1]):
                obs[j] = O[t, j]
            if w_col >= 0:
                obs[w_col] = theta
            s = ac_step_core(obs, r, learn, False, tc, la, sc)
            if s != 0:
                state[0], state[1], state[2], state[3] = theta, vel, r, head
                return t, s
            cmd = a_out[0]
        else:
            cmd = gain * (goal[t] - theta)
        if cmd > v_max:
            cmd = v_max
        elif cmd < -v_max:
            cmd = -v_max
        queue[head] = cmd
        delayed = queue[(head - delay_steps) % L]
        head = (head + 1) % L
        theta, vel = servo_update(theta, vel, delayed, k, v_max, low, high, dt)  # the 2013 arm's wrist
        nt = target[t + 1] if t + 1 < T else target[t]
        r = -abs(nt - theta)
        out_theta[t] = theta
        out_reward[t] = r
        out_cmd[t] = cmd
    state[0], state[1], state[2], state[3] = theta, vel, r, head
    return -1, 0


def run_wrist(
    O: np.ndarray,
    target: np.ndarray,
    mode: np.ndarray,
    *,
    goal: np.ndarray | None = None,
    learner: ActorCritic | None = None,
    w_col: int = -1,
    learn: bool = True,
    actuator: WristActuator | None = None,
    theta0: float = 0.0,
) -> dict[str, np.ndarray]:
    """Run a wrist controller over a stream.

    Parameters
    ----------
    O : (T, d) controller inputs (the wrist column is overwritten with the simulated wrist).
    target : (T,) wrist target (rad).
    mode : (T,) 0 for the direct controller towards ``goal``, 1 for the actor-critic.
    goal : (T,) goal of the direct controller (default: the target).
    learner : the actor-critic (needed where ``mode == 1``); it continues from its state.
    w_col : column of ``O`` that holds the wrist angle (-1: none).

    Returns
    -------
    dict with ``theta`` (wrist angle after each step), ``reward`` and ``command``.
    """
    a = actuator or WristActuator()
    T = len(target)
    O = np.ascontiguousarray(O, dtype=np.float64)
    goal = np.ascontiguousarray(target if goal is None else goal, dtype=np.float64)
    mode = np.ascontiguousarray(mode, dtype=np.int64)
    if O.shape[0] != T or goal.shape != (T,) or mode.shape != (T,):
        raise ValueError("O, target, goal and mode must have the same number of steps")
    if not (np.isfinite(O).all() and np.isfinite(target).all() and np.isfinite(goal).all()):
        raise ValueError("the wrist stream holds non-finite values")
    if (mode == 1).any() and learner is None:
        raise ValueError("an actor-critic learner is needed where mode == 1")
    if learner is not None and (learner.n_actions != 1 or learner.tiles.n_inputs != O.shape[1]):
        raise ValueError(f"the learner must have 1 action and {O.shape[1]} inputs")
    out = {k: np.zeros(T) for k in ("theta", "reward", "command")}
    state = np.array([float(theta0), 0.0, 0.0, 0.0])
    queue = np.zeros(a.delay_steps + 1)
    start = 0
    while True:
        p = learner.kernel_args if learner is not None else _dummy_args()
        t, s = _wrist_loop(
            O,
            int(w_col),
            np.ascontiguousarray(target, float),
            goal,
            mode,
            bool(learn),
            p,
            start,
            a.k,
            a.v_max,
            a.low,
            a.high,
            a.dt,
            float(a.gain),
            state,
            queue,
            out["theta"],
            out["reward"],
            out["command"],
        )
        if s == 0:
            return out
        learner.handle_status(s, O[t], f"at step {t}", row=t)  # grows the trace, or raises naming the step
        start = t


_DUMMY = None


def _dummy_args():
    """A tiny actor-critic's arguments, for runs without one (the kernel needs a value of the type)."""
    global _DUMMY
    if _DUMMY is None:
        from ...features import TileCoder, Tiling

        _DUMMY = ActorCritic(
            TileCoder([(0, 1)], [Tiling((0,), 2, 1)]),
            1,
            alpha_v=0.0,
            alpha_mu=0.0,
            gamma=0.0,
            lambda_v=0.0,
            lambda_w=0.0,
        )
    return _DUMMY.kernel_args
