"""Rewards: the 2011 goal reward, the 2013 error reward, and the trace that
carries sparse human key presses (2011)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["GoalReward", "ErrorReward", "HumanRewardTrace"]


@dataclass(frozen=True)
class GoalReward:
    """+``hit`` when every joint is within ``tolerance`` rad of its target, else ``miss`` (2011: 1.0, -0.5, 0.1)."""

    tolerance: float = 0.1
    hit: float = 1.0
    miss: float = -0.5

    def __call__(self, angles, targets) -> float:
        a, t = np.asarray(angles, float), np.asarray(targets, float)
        if not (np.isfinite(a).all() and np.isfinite(t).all()):
            raise ValueError("GoalReward: angles and targets must be finite")
        return self.hit if bool(np.all(np.abs(a - t) <= self.tolerance)) else self.miss


@dataclass(frozen=True)
class ErrorReward:
    """``-|target - angle|`` in rad (2013: the wrist)."""

    def __call__(self, angle: float, target: float) -> float:
        r = -abs(float(target) - float(angle))
        if not np.isfinite(r):
            raise ValueError("ErrorReward: angle and target must be finite")
        return r


class HumanRewardTrace:
    """The 2011 paper's decaying trace of human rewards: ``r_{t+1} = decay * r_t + r_h``.

    The trace is held at zero once it falls below ``threshold`` in magnitude.
    The paper's ``decay = 0.01`` fades within two 5 ms steps, far shorter than
    human reaction times that the text says it bridges; it is the default
    here, and the replication reports what a longer trace changes.
    """

    def __init__(self, decay: float = 0.01, threshold: float = 1e-3) -> None:
        if not 0 <= decay < 1:
            raise ValueError(f"decay must be in [0, 1), got {decay}")
        self.decay, self.threshold = float(decay), float(threshold)
        self.r = 0.0

    def reset(self) -> None:
        self.r = 0.0

    def __call__(self, r_h: float = 0.0) -> float:
        """Add this step's key press (0 when none) and return the reward for the step."""
        if not np.isfinite(r_h):
            raise ValueError("human reward is not finite")
        r = self.decay * self.r + float(r_h)
        self.r = 0.0 if abs(r) < self.threshold else r
        return self.r
