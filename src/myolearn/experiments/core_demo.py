"""A short learning session with the core (the interim ``myolearn demo``).

A reduced version of the Pilarski et al. 2011 task, self-contained: two
joints (elbow, wrist) driven by velocity commands in AX-12 units
([-1023, 1023], about 0.111 rpm per unit), three target poses (reach, relax,
retract) cued every 2 s by two noisy differential "EMG" signals, the 2011
goal reward (+1 when both joints are within 0.1 rad of their targets, else
-0.5), and the 2011 actor-critic with its 4,636,426-feature tile coding.
Training alternates with frozen evaluation; the fraction of evaluation time
spent inside the target region is printed as learning goes on.

The full replication (simulated Smart Arm, simulated subject and trainer,
real recordings) is ``myolearn replicate pilarski2011``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..features import TileCoder, Tiling
from ..learn import ActorCritic

__all__ = ["CoreDemo", "run_core_demo"]

RAD_PER_S_PER_UNIT = 0.111 * 2 * np.pi / 60  # AX-12 speed unit: about 0.111 rpm
POSES = np.array([[1.4, 0.5], [0.6, 0.0], [0.2, -0.5]])  # (elbow, wrist) targets in rad: reach, relax, retract
LIMITS = np.array([[0.0, 2.0], [-1.0, 1.0]])  # joint ranges in rad
EMG = np.array([[0.8, -0.6], [0.0, 0.0], [-0.7, 0.7]])  # mean differential signals per pose


@dataclass
class CoreDemo:
    """The reduced two-joint task (see the module docstring). ``dt`` in s."""

    dt: float = 0.005
    hold: float = 2.0
    noise: float = 0.15
    seed: int = 0

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed)
        self.tiles = TileCoder(
            [tuple(LIMITS[1]), tuple(LIMITS[0]), (-1.0, 1.0), (-1.0, 1.0)],
            [Tiling((0, 1, 2, 3), n, 25) for n in (5, 8, 12, 20)],
        )
        m = self.tiles.n_active
        self.agent = ActorCritic(self.tiles, 2, alpha_v=0.1 / m, alpha_mu=0.01 / m, gamma=0.99, lambda_v=0.3,
                                 lambda_w=0.3, sigma_c=1023.0, sigma_min=1.0, action_low=-1023.0,
                                 action_high=1023.0, seed=self.seed)
        self.q = POSES[1].copy()
        self.t = 0

    def _obs(self, pose: int) -> np.ndarray:
        s = EMG[pose] + self.noise * self.rng.standard_normal(2)
        return np.array([self.q[1], self.q[0], s[0], s[1]])

    def session(self, steps: int, learn: bool) -> float:
        """Run ``steps`` steps; returns the fraction of them with both joints on target."""
        ag = self.agent
        ag.learning, ag.greedy = learn, not learn
        per_pose = int(self.hold / self.dt)
        pose = (self.t // per_pose) % 3
        a = ag.start(self._obs(pose))
        hits = 0
        for _ in range(steps):
            self.t += 1
            self.q = np.clip(self.q + a * RAD_PER_S_PER_UNIT * self.dt, LIMITS[:, 0], LIMITS[:, 1])
            pose = (self.t // per_pose) % 3
            on = bool(np.all(np.abs(self.q - POSES[pose]) < 0.1))
            hits += on
            a = ag.step(1.0 if on else -0.5, self._obs(pose))
        return hits / steps


def run_core_demo(rounds: int = 8, train_steps: int = 75_000, eval_steps: int = 6_000, seed: int = 0,
                  echo=None) -> list[float]:
    """Alternate training and frozen evaluation; returns the on-target fraction after each round."""
    try:
        from tqdm import tqdm, trange
        echo = echo or tqdm.write
    except ImportError:  # pragma: no cover
        trange, echo = range, echo or print
    demo = CoreDemo(seed=seed)
    echo(f"2011 actor-critic: {demo.tiles.n_features:,} features, {demo.tiles.n_active} active")
    fractions = [demo.session(eval_steps, learn=False)]
    echo(f"  before learning: on target {fractions[0]:6.1%} of the time")
    for r in trange(rounds, desc="learning", unit="round", leave=False):
        demo.session(train_steps, learn=True)
        fractions.append(demo.session(eval_steps, learn=False))
        echo(f"  after {(r + 1) * train_steps:>9,} steps ({(r + 1) * train_steps * demo.dt / 60:4.1f} min of "
             f"5 ms data): on target {fractions[-1]:6.1%}")
    echo(f"never moving scores {fractions[0]:.1%} (the relax pose); best after learning {max(fractions[1:]):.1%}")
    return fractions
