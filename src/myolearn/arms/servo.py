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

The physics is one compiled function, :func:`servo_update` (one joint, one
``dt``), used by :class:`ServoModel` and by the 2013 wrist loop
(:mod:`myolearn.papers.pilarski2013.wrist`) alike.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = ["JointSpec", "ServoModel", "servo_update", "servo_step"]


@njit(cache=True)
def servo_update(
    position: float, velocity: float, delayed: float, k: float, vmax: float, low: float, high: float, dt: float
) -> tuple[float, float]:
    """One joint over one ``dt``: its velocity lags towards the (delayed) command by ``k = 1 - exp(-dt/tau)``,
    is limited to ``+-vmax``, moves the position, which stays in ``[low, high]`` (a velocity pushing out is
    zeroed there). Returns (position, velocity) in rad and rad/s."""
    v = velocity + (delayed - velocity) * k
    if v > vmax:
        v = vmax
    elif v < -vmax:
        v = -vmax
    p = position + v * dt
    if p <= low:
        p = low
        if v < 0:
            v = 0.0
    elif p >= high:
        p = high
        if v > 0:
            v = 0.0
    return p, v


@njit(cache=True)
def servo_step(queue, head, delay_steps, command, position, velocity, k, vmax, low, high, dt) -> int:
    """Every joint over one ``dt`` (:func:`servo_update`), in place: ``command`` enters the delay line
    ``queue`` (rows of commands, one column per joint) at ``head``, each joint takes the command given
    ``delay_steps[j]`` steps ago. Returns the delay line's next head."""
    L = queue.shape[0]
    n = command.shape[0]
    for j in range(n):
        queue[head, j] = command[j]
    for j in range(n):
        position[j], velocity[j] = servo_update(
            position[j], velocity[j], queue[(head - delay_steps[j]) % L, j], k[j], vmax[j], low[j], high[j], dt
        )
    return (head + 1) % L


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
    delay_steps : int64 ndarray (n_joints,): each joint's command delay in steps of ``dt``
        (its :attr:`JointSpec.delay` / ``dt``, rounded).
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
        self.delay_steps = np.array([int(round(j.delay / self.dt)) for j in self.joints], dtype=np.int64)
        self._queue = np.zeros((int(self.delay_steps.max()) + 1, len(self.joints)))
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

    def warm_up(self) -> None:
        """Compile (or load) the servo step before a clock starts: one step on copies, the state untouched."""
        servo_step(
            self._queue.copy(), self._head, self.delay_steps, np.zeros(self.n_joints), self.position.copy(),
            self.velocity.copy(), self.k, self.vmax, self.low, self.high, self.dt,
        )  # fmt: skip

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
        p, v = self.position.copy(), self.velocity.copy()  # new arrays each step, as callers may hold the last
        self._head = servo_step(
            self._queue, self._head, self.delay_steps, c, p, v, self.k, self.vmax, self.low, self.high, self.dt
        )
        self.position, self.velocity = p, v
        return p
