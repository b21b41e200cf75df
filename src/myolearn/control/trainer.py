"""A simulated human trainer for the 2011 experiment (sparse +/- key presses).

The model: the trainer watches the arm and its target pose as they were
``reaction`` seconds ago (log-normal, median 0.5 s, drawn per press), and
presses at most once per ``refractory`` s (0.4 s), at a rate of
``press_rate`` presses per second while something deserves comment:

* ``+0.5`` when every joint is within ``tolerance`` (0.1 rad) of its target,
  or is clearly moving toward it (the error shrinking faster than
  ``progress`` rad/s);
* ``-0.5`` when the arm is off target and not getting closer;
* with probability ``inconsistency`` (10 %) a press has the wrong sign, and
  while the arm rests on target the trainer comments only a quarter as often
  (people tire of approving a correct pose).

Between presses the reward is 0; the learner sees the presses through
:class:`~myolearn.control.HumanRewardTrace`.
"""

from __future__ import annotations

from collections import deque

import numpy as np

__all__ = ["SimulatedTrainer"]


class SimulatedTrainer:
    """Sparse, delayed, sometimes inconsistent +/-0.5 rewards (see the module docstring)."""

    def __init__(self, dt: float = 0.005, seed: int = 0, tolerance: float = 0.1, reward: float = 0.5,
                 press_rate: float = 1.5, refractory: float = 0.4, reaction_median: float = 0.5,
                 inconsistency: float = 0.1, progress: float = 0.2) -> None:
        self.dt = float(dt)
        self.rng = np.random.default_rng(seed)
        self.tolerance, self.reward = float(tolerance), float(reward)
        self.press_rate, self.refractory = float(press_rate), float(refractory)
        self.reaction_median, self.inconsistency, self.progress = reaction_median, inconsistency, progress
        self._hist: deque = deque(maxlen=int(3.0 / self.dt) + 2)
        self._last_press = -np.inf
        self.t = 0.0
        self.presses = 0

    def __call__(self, angles, targets) -> float:
        """Observe this step's arm and target; returns 0 or a key press (+/-0.5)."""
        a, g = np.asarray(angles, float), np.asarray(targets, float)
        if not (np.isfinite(a).all() and np.isfinite(g).all()):
            raise ValueError("SimulatedTrainer: angles and targets must be finite")
        self.t += self.dt
        self._hist.append(float(np.max(np.abs(a - g))))
        if self.t - self._last_press < self.refractory:
            return 0.0
        lag = int(self.rng.lognormal(np.log(self.reaction_median), 0.3) / self.dt)
        if lag + 10 >= len(self._hist):
            return 0.0
        err = self._hist[-1 - lag]
        before = self._hist[-1 - lag - 10]
        closing = (before - err) / (10 * self.dt) > self.progress
        on = err <= self.tolerance
        rate = self.press_rate * (0.25 if on else 1.0)
        if self.rng.random() >= rate * self.dt:
            return 0.0
        r = self.reward if (on or closing) else -self.reward
        if self.rng.random() < self.inconsistency:
            r = -r
        self._last_press = self.t
        self.presses += 1
        return r
