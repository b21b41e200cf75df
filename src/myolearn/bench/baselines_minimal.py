"""A minimal hand-written numba loop of Algorithm 1 (Pilarski et al. 2011): the speed baseline of ``ac2011_run``.

One compiled function replays a recording: per step it tile-codes the
observation, computes the TD error, decays and extends sparse traces, updates
the weights along them, drops trace rows below ``threshold`` and draws the
next action. It does what :class:`~myolearn.learn.ActorCritic` computes with
the 2011 settings (accumulating critic trace, traces decaying by
``gamma * lambda``, mean update ``(a - mu) x``, sigma update
``[(a - mu)^2 / sigma^2 - 1] x``, sigma's exponent capped at 700, the
gradients of the drawn action, the clipped action returned, the same
xoshiro256** normal deviates), and nothing else. Compared to ActorCritic it
leaves out:

* validation: no finiteness checks of observations, rewards, the TD error or
  the weights, no status codes, no shape checks (bad input gives garbage);
* tile-coding options: no hashing, no integer inputs, no uniform offsets, no
  clip counts; every tiling covers all inputs, and the bias unit is always on;
* learner options: no replacing traces, no score or 2013 updates, no held
  actions, no greedy mode, no frozen actors, no per-column step sizes, no
  ``lambda``-only decay;
* state: no checkpoints (``get_state``/``set_state``), no lazily allocated
  weights (the matrix is allocated and written at construction), no
  ``step()`` API: only the whole-recording :meth:`MinimalActorCritic.run`.

The traces are a list of active rows: ``idx[:n]`` feature indices, ``val[:n]``
their 1 + 2 A trace values, ``pos[f]`` one plus the row of feature ``f``;
each step multiplies the rows by the decay, adds the gradients at the active
features, adds ``alpha delta e`` to the weights and drops the rows whose every
value is below ``threshold`` in magnitude (the last row takes its place).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit

from ..learn import ActorCritic
from ..learn.rng import normal, seed_state

__all__ = ["MinimalActorCritic"]


@njit(cache=True)
def _replay(
    O,
    R,
    out,
    lo,
    inv_span,
    res,
    shift,
    stride,
    base,
    bias,
    W,
    idx,
    val,
    pos,
    n_arr,
    rng,
    x,
    pol,
    alpha_v,
    alpha_w,
    gamma,
    decay,
    log_sigma_c,
    sigma_min,
    low,
    high,
    threshold,
    started,
):
    """Replay rows ``O[t]`` (rewards ``R[t]``) from row 0; returns the first row not done (``O.shape[0]``: all).

    Written for the 2011 problem: 4 inputs, 2 actions, ``W`` (n, 5) with the columns v, w_mu_0, w_sigma_0,
    w_mu_1, w_sigma_1. ``pol = [v.x, mu_0, sigma_0, a_0, mu_1, sigma_1, a_1]`` at the current state ``x``
    (carried between calls, as are ``started``, the traces and the generator). The trace rows are kept
    already multiplied by the next step's decay (so a step passes over them once). A row is left undone (and
    the call returns) when the traces have no room for its active features.
    """
    T = O.shape[0]
    n_til = res.shape[0]
    m = n_til + 1
    xn = np.empty(m, dtype=np.int64)
    lo0, lo1, lo2, lo3 = lo[0], lo[1], lo[2], lo[3]
    is0, is1, is2, is3 = inv_span[0], inv_span[1], inv_span[2], inv_span[3]
    for t in range(T):
        # tile coding: one tile per tiling, then the bias unit
        u0 = min(max((O[t, 0] - lo0) * is0, 0.0), 1.0)
        u1 = min(max((O[t, 1] - lo1) * is1, 0.0), 1.0)
        u2 = min(max((O[t, 2] - lo2) * is2, 0.0), 1.0)
        u3 = min(max((O[t, 3] - lo3) * is3, 0.0), 1.0)
        for k in range(n_til):
            N = res[k]
            c0 = min(np.int64(u0 * N + shift[k, 0]), N - 1)
            c1 = min(np.int64(u1 * N + shift[k, 1]), N - 1)
            c2 = min(np.int64(u2 * N + shift[k, 2]), N - 1)
            c3 = min(np.int64(u3 * N + shift[k, 3]), N - 1)
            xn[k] = base[k] + c0 * stride[k, 0] + c1 * stride[k, 1] + c2 * stride[k, 2] + c3 * stride[k, 3]
        xn[n_til] = bias
        if started:
            n = n_arr[0]
            if n + m > idx.shape[0]:
                return t
            v_next = 0.0
            for s in range(m):
                v_next += W[xn[s], 0]
            delta = R[t] + gamma * v_next - pol[0]
            d0 = pol[3] - pol[1]
            d1 = pol[6] - pol[4]
            g1, g3 = d0, d1
            g2 = d0 * d0 / (pol[2] * pol[2]) - 1.0
            g4 = d1 * d1 / (pol[5] * pol[5]) - 1.0
            # e <- decay e + g x (the rows hold decay e already)
            for s in range(m):
                f = x[s]
                p = pos[f] - 1
                if p < 0:
                    p = n
                    idx[p] = f
                    val[p, 0] = 0.0
                    val[p, 1] = 0.0
                    val[p, 2] = 0.0
                    val[p, 3] = 0.0
                    val[p, 4] = 0.0
                    pos[f] = p + 1
                    n += 1
                val[p, 0] += 1.0
                val[p, 1] += g1
                val[p, 2] += g2
                val[p, 3] += g3
                val[p, 4] += g4
            # w <- w + alpha delta e; rows below the threshold are dropped, the others decayed for the next step
            av = alpha_v * delta
            aw = alpha_w * delta
            r = 0
            while r < n:
                f = idx[r]
                e0, e1, e2, e3, e4 = val[r, 0], val[r, 1], val[r, 2], val[r, 3], val[r, 4]
                W[f, 0] += av * e0
                W[f, 1] += aw * e1
                W[f, 2] += aw * e2
                W[f, 3] += aw * e3
                W[f, 4] += aw * e4
                if max(abs(e0), abs(e1), abs(e2), abs(e3), abs(e4)) >= threshold:
                    val[r, 0] = e0 * decay
                    val[r, 1] = e1 * decay
                    val[r, 2] = e2 * decay
                    val[r, 3] = e3 * decay
                    val[r, 4] = e4 * decay
                    r += 1
                    continue
                pos[f] = 0
                n -= 1
                if r < n:  # the last row takes its place (and is updated in turn)
                    f2 = idx[n]
                    idx[r] = f2
                    val[r, 0], val[r, 1], val[r, 2], val[r, 3], val[r, 4] = (
                        val[n, 0],
                        val[n, 1],
                        val[n, 2],
                        val[n, 3],
                        val[n, 4],
                    )
                    pos[f2] = r + 1
            n_arr[0] = n
        # the policy at the new state, and the next action
        v = 0.0
        mu0 = 0.0
        mu1 = 0.0
        ls0 = log_sigma_c
        ls1 = log_sigma_c
        for s in range(m):
            f = xn[s]
            x[s] = f
            v += W[f, 0]
            mu0 += W[f, 1]
            ls0 += W[f, 2]
            mu1 += W[f, 3]
            ls1 += W[f, 4]
        sg0 = max(np.exp(min(ls0, 700.0)), sigma_min)
        sg1 = max(np.exp(min(ls1, 700.0)), sigma_min)
        a0 = mu0 + sg0 * normal(rng)
        a1 = mu1 + sg1 * normal(rng)
        pol[0], pol[1], pol[2], pol[3], pol[4], pol[5], pol[6] = v, mu0, sg0, a0, mu1, sg1, a1
        out[t, 0] = min(max(a0, low), high)
        out[t, 1] = min(max(a1, low), high)
        started = True
    return T


class MinimalActorCritic:
    """Algorithm 1 of Pilarski et al. 2011 over an unhashed grid tile coder, as one compiled loop.

    Parameters
    ----------
    ranges : sequence of (low, high)
        Range of each input (normalised to [0, 1] and clipped into it).
    resolutions : sequence of int
        Tiles per axis of each tiling group (2011: 5, 8, 12, 20); every group tiles all inputs.
    n_tilings : int
        Offset tilings per group (2011: 25), displaced by ``frac(t (2k + 1) / n_tilings)`` tile widths along
        axis ``k`` (the "asymmetric" offsets of :class:`~myolearn.features.TileCoder`).
    alpha_v, alpha_w : float
        Critic and actor step sizes (per step, not per active feature).
    gamma, lambda_ : float
        Discount and trace decay (traces decay by ``gamma * lambda_``).
    sigma_c, sigma_min : float
        Initial sigma and its lower bound (action units).
    low, high : float
        Actuator range (action units): actions are clipped into it.
    seed : int
        Seed of the xoshiro256** generator (:func:`~myolearn.learn.rng.seed_state`).
    threshold : float
        Trace rows below it in every column are dropped.
    capacity : int
        Initial number of trace rows (doubled when full).

    Notes
    -----
    The problem is the 2011 one: 4 inputs (``ranges`` has 4 entries) and 2 Gaussian actors. The weights ``W``
    (n_features, 5) have the columns v, w_mu_0, w_sigma_0, w_mu_1, w_sigma_1 of :class:`~myolearn.learn.ActorCritic`.
    """

    def __init__(
        self,
        ranges: Sequence[tuple[float, float]],
        resolutions: Sequence[int] = (5, 8, 12, 20),
        n_tilings: int = 25,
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
        threshold: float = 1e-8,
        capacity: int = 4096,
    ) -> None:
        rng_ = np.asarray(ranges, dtype=np.float64)
        if rng_.shape != (4, 2) or not (rng_[:, 1] > rng_[:, 0]).all():
            raise ValueError(f"ranges must be 4 (low, high) pairs with high > low, got {ranges!r}")
        d = 4
        self.lo = rng_[:, 0].copy()
        self.inv_span = 1.0 / (rng_[:, 1] - rng_[:, 0])
        rows = [(int(N), t) for N in resolutions for t in range(int(n_tilings))]
        self.res = np.array([N for N, _ in rows], dtype=np.int64)
        self.shift = np.array([[((t * (2 * j + 1)) % n_tilings) / n_tilings for j in range(d)] for _, t in rows])
        self.stride = np.array([[N**j for j in range(d)] for N, _ in rows], dtype=np.int64)
        self.base = np.cumsum([0] + [N**d for N, _ in rows])
        self.bias = int(self.base[-1])
        self.base = self.base[:-1].astype(np.int64)
        self.n_features = self.bias + 1
        self.n_active = len(rows) + 1
        self.n_actions = A = 2
        self.W = np.zeros((self.n_features, 1 + 2 * A))
        self.W.fill(0.0)  # resident now (ActorCritic's prefault=True)
        self.pos = np.zeros(self.n_features, dtype=np.int32)
        self.pos.fill(0)
        self.idx = np.zeros(capacity, dtype=np.int64)
        self.val = np.zeros((capacity, 1 + 2 * A))
        self.n = np.zeros(1, dtype=np.int64)
        self.rng = seed_state(seed)
        self.x = np.zeros(self.n_active, dtype=np.int64)
        self.pol = np.zeros(1 + 3 * A)
        self.started = False
        self.consts = (
            float(alpha_v),
            float(alpha_w),
            float(gamma),
            float(gamma * lambda_),
            float(np.log(sigma_c)),
            float(sigma_min),
            float(low),
            float(high),
            float(threshold),
        )

    @classmethod
    def like(cls, learner: ActorCritic) -> MinimalActorCritic:
        """The loop with ``learner``'s configuration and seed (the 2011 one; anything else is a ValueError)."""
        tc, ac = learner.tiles, learner
        supported = (
            tc.n_inputs == 4
            and ac.n_actions == 2
            and tc.bias
            and tc.memory_size is None
            and not tc.integer_inputs
            and tc.offsets == "asymmetric"
            and len({t.n_tilings for t in tc.tilings}) == 1
            and all(t.inputs == (0, 1, 2, 3) for t in tc.tilings)
            and ac.critic_trace == "accumulating"
            and (ac.mean_update, ac.sigma_update, ac.trace_form) == ("paper", "pilarski2011", "gamma_lambda")
            and ac.hold_steps == 1
            and ac.alpha_sigma == ac.alpha_mu
            and ac.lambda_v == ac.lambda_w
            and len(set(ac.action_low)) == 1
            and len(set(ac.action_high)) == 1
        )
        if not supported:
            raise ValueError(f"MinimalActorCritic does only the 2011 configuration, not {ac.params()}")
        return cls(
            tc.ranges,
            [t.resolution for t in tc.tilings],
            tc.tilings[0].n_tilings,
            alpha_v=ac.alpha_v,
            alpha_w=ac.alpha_mu,
            gamma=ac.gamma,
            lambda_=ac.lambda_v,
            sigma_c=ac.sigma_c,
            sigma_min=ac.sigma_min,
            low=float(ac.action_low[0]),
            high=float(ac.action_high[0]),
            seed=ac.seed,
            threshold=ac.trace.threshold,
        )

    def run(self, observations: np.ndarray, rewards: np.ndarray) -> np.ndarray:
        """Replay a recording: ``observations`` (T, n_inputs), ``rewards`` (T,) (``rewards[t]`` on arriving at
        ``observations[t]``; ``rewards[0]`` is ignored on a fresh learner). Returns the clipped actions (T, A)."""
        O = np.ascontiguousarray(observations, dtype=np.float64)
        R = np.ascontiguousarray(rewards, dtype=np.float64)
        out = np.zeros((O.shape[0], self.n_actions))
        t = 0
        while t < O.shape[0]:
            done = _replay(
                O[t:],
                R[t:],
                out[t:],
                self.lo,
                self.inv_span,
                self.res,
                self.shift,
                self.stride,
                self.base,
                self.bias,
                self.W,
                self.idx,
                self.val,
                self.pos,
                self.n,
                self.rng,
                self.x,
                self.pol,
                *self.consts,
                self.started or t > 0,
            )
            self.started = self.started or done > 0
            t += done
            if t < O.shape[0]:  # the traces are full: double them and go on
                n, cap = int(self.n[0]), 2 * self.idx.shape[0]
                idx, val = np.zeros(cap, dtype=np.int64), np.zeros((cap, self.val.shape[1]))
                idx[:n], val[:n] = self.idx[:n], self.val[:n]
                self.idx, self.val = idx, val
        return out
