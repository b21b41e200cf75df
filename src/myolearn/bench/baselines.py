"""Textbook dense-numpy learners, used as in-process baselines by the benchmarks.

They do the arithmetic of :mod:`myolearn.learn` (with its defaults) on
full-length vectors, the way the papers' Algorithm 1 reads: every step
touches every feature, and no trace is ever pruned. They are deliberately
plain; the benchmarks report myolearn's speed as a ratio to them measured in
the same process, which stays meaningful on a noisy machine. A test holds
them to the dense reference of ``tests/reference.py``.
"""

from __future__ import annotations

import numpy as np

from ..features import TileCoder

__all__ = ["DenseActorCritic"]


class DenseActorCritic:
    """Algorithm 1 of Pilarski et al. 2011 with dense numpy vectors, as :class:`~myolearn.learn.ActorCritic`
    computes it by default: accumulating traces decaying by ``gamma * lambda_``, the mean update
    ``(a - mu) x``, the sigma update ``[(a - mu)^2 / sigma^2 - 1] x``, sigma's exponent capped at 700, the
    gradients of the drawn (unclipped) action and the clipped one returned."""

    def __init__(
        self,
        tiles: TileCoder,
        n_actions: int,
        *,
        alpha_v: float,
        alpha_w: float,
        gamma: float,
        lambda_: float,
        sigma_c: float,
        sigma_min: float,
        low: float,
        high: float,
        seed: int = 0,
    ) -> None:
        n = tiles.n_features
        self.tiles, self.A = tiles, n_actions
        self.v = np.zeros(n)
        self.ev = np.zeros(n)
        self.wm = np.zeros((n_actions, n))
        self.ws = np.zeros((n_actions, n))
        self.em = np.zeros((n_actions, n))
        self.es = np.zeros((n_actions, n))
        self.alpha_v, self.alpha_w, self.gamma, self.lam = alpha_v, alpha_w, gamma, lambda_
        self.decay = gamma * lambda_  # ActorCritic's trace_form="gamma_lambda"
        self.log_sc, self.sigma_min, self.low, self.high = np.log(sigma_c), sigma_min, low, high
        self.rng = np.random.default_rng(seed)
        self.x = None

    def _features(self, obs):
        x = np.zeros(self.v.shape[0])
        np.add.at(x, self.tiles.indices(obs), 1.0)
        return x

    def _act(self):
        self.mu = self.wm @ self.x
        self.sigma = np.maximum(np.exp(np.minimum(self.ws @ self.x + self.log_sc, 700.0)), self.sigma_min)
        self.a = self.rng.normal(self.mu, self.sigma)
        return np.clip(self.a, self.low, self.high)

    def start(self, obs):
        self.x = self._features(obs)
        return self._act()

    def step(self, reward, obs):
        xn = self._features(obs)
        delta = reward + self.gamma * self.v @ xn - self.v @ self.x
        self.ev = self.decay * self.ev + self.x
        self.v += self.alpha_v * delta * self.ev
        d = self.a - self.mu
        self.em = self.decay * self.em + d[:, None] * self.x[None, :]
        self.wm += self.alpha_w * delta * self.em
        self.es = self.decay * self.es + (d**2 / self.sigma**2 - 1)[:, None] * self.x[None, :]
        self.ws += self.alpha_w * delta * self.es
        self.x = xn
        return self._act()
