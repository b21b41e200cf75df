"""A simulated servo: velocity command -> joint motion, with the imperfections
of a real actuator.

Each joint follows its velocity command through, in order:

1. a transport delay of ``delay`` seconds (commands take effect late: bus,
   firmware and the 2013 paper's "minor but consistent delay");
2. a first-order lag with time constant ``tau`` seconds (the motor's
   acceleration), ``v <- v + (v_cmd - v) (1 - exp(-dt / tau))``;
3. a velocity limit ``max_velocity`` (rad/s);
4. the joint's position limits: the position is clipped into
   ``[low, high]``, and a velocity pushing further out is zeroed.

So a joint never leaves its limits and never moves faster than its limit,
whatever the command stream (a hypothesis test checks both).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["JointSpec", "ServoModel"]


@dataclass(frozen=True)
class JointSpec:
    """One joint: name, position limits (rad), velocity limit (rad/s), lag (s), delay (s), rest position."""

    name: str
    low: float
    high: float
    max_velocity: float
    tau: float = 0.02
    delay: float = 0.0
    rest: float | None = None

    def __post_init__(self) -> None:
        if not (np.isfinite(self.low) and np.isfinite(self.high) and self.low < self.high):
            raise ValueError(f"joint {self.name!r}: limits must be finite with low < high")
        if not self.max_velocity > 0 or self.tau < 0 or self.delay < 0:
            raise ValueError(f"joint {self.name!r}: max_velocity must be > 0, tau and delay >= 0")
        if self.rest is not None and not self.low <= self.rest <= self.high:
            raise ValueError(f"joint {self.name!r}: rest {self.rest} is outside [{self.low}, {self.high}]")

    @property
    def home(self) -> float:
        return 0.5 * (self.low + self.high) if self.rest is None else self.rest


class ServoModel:
    """Several simulated servos stepped together at a fixed ``dt`` (s).

    Attributes
    ----------
    position, velocity : ndarray (n_joints,) in rad and rad/s.
    """

    def __init__(self, joints: Sequence[JointSpec], dt: float) -> None:
        if not dt > 0:
            raise ValueError(f"dt must be > 0, got {dt}")
        self.joints = tuple(joints)
        self.dt = float(dt)
        self.low = np.array([j.low for j in self.joints])
        self.high = np.array([j.high for j in self.joints])
        self.vmax = np.array([j.max_velocity for j in self.joints])
        tau = np.array([j.tau for j in self.joints])
        self.k = np.where(tau > 0, 1.0 - np.exp(-self.dt / np.where(tau > 0, tau, 1.0)), 1.0)
        self.lag_steps = np.array([int(round(j.delay / self.dt)) for j in self.joints])
        self._queue = np.zeros((int(self.lag_steps.max()) + 1, len(self.joints)))
        self._head = 0
        self.reset()

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    def reset(self, position: Sequence[float] | None = None) -> None:
        """Stop and place the joints (default: each joint's home)."""
        p = np.array([j.home for j in self.joints]) if position is None else np.asarray(position, float)
        if p.shape != (self.n_joints,) or not np.isfinite(p).all():
            raise ValueError(f"position must be {self.n_joints} finite numbers")
        self.position = np.clip(p, self.low, self.high)
        self.velocity = np.zeros(self.n_joints)
        self._queue[:] = 0.0

    def step(self, command: Sequence[float]) -> np.ndarray:
        """Advance one ``dt`` under velocity ``command`` (rad/s); returns the new positions.

        Non-finite commands raise ValueError (naming the joint) and the arm
        does not move.
        """
        c = np.asarray(command, dtype=np.float64)
        if c.shape != (self.n_joints,):
            raise ValueError(f"command must have {self.n_joints} values, got shape {c.shape}")
        if not np.isfinite(c).all():
            j = int(np.flatnonzero(~np.isfinite(c))[0])
            raise ValueError(f"command for joint {self.joints[j].name!r} is not finite ({c[j]!r})")
        L = self._queue.shape[0]
        self._queue[self._head] = c
        idx = (self._head - self.lag_steps) % L  # the command given lag_steps steps ago, per joint
        delayed = self._queue[idx, np.arange(self.n_joints)]
        self._head = (self._head + 1) % L
        v = self.velocity + (delayed - self.velocity) * self.k
        v = np.clip(v, -self.vmax, self.vmax)
        p = self.position + v * self.dt
        at_low, at_high = p <= self.low, p >= self.high
        p = np.clip(p, self.low, self.high)
        v = np.where((at_low & (v < 0)) | (at_high & (v > 0)), 0.0, v)
        self.position, self.velocity = p, v
        return p
