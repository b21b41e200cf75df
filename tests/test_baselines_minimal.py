"""The minimal hand-written loop of Algorithm 1 (the ac2011_run speed baseline) against the dense reference,
ActorCritic.run and DenseActorCritic."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from myolearn.bench.baselines import DenseActorCritic
from myolearn.bench.baselines_minimal import MinimalActorCritic
from myolearn.bench.core import pilarski2011_learner, pilarski2011_tiles, smooth_stream
from myolearn.features import TileCoder, Tiling
from myolearn.learn import ActorCritic
from myolearn.learn.rng import normal_array, seed_state
from reference import actor_critic as dense_reference
from reference import tiles_unhashed


def reference_indices(O, ranges, resolutions, n_tilings):
    """Active features of each row by the reference tile coder (clipped into the ranges, bias unit last)."""
    lo, hi = np.array(ranges).T
    X, base = [], 0
    for o in O:
        u = np.clip((o - lo) / (hi - lo), 0.0, 1.0)
        row, base = [], 0
        for N in resolutions:
            row += tiles_unhashed(u, N, n_tilings, base)
            base += n_tilings * N**4
        X.append(row + [base])
    return np.array(X), base + 1


@given(
    st.lists(st.integers(1, 4), min_size=1, max_size=2),
    st.integers(1, 3),
    st.integers(0, 2**31),
    st.integers(2, 40),
    st.floats(0.0, 1.0),
)
def test_matches_the_dense_reference(resolutions, n_tilings, seed, T, lam):
    rng = np.random.default_rng(seed)
    ranges = [(-1.0, 2.0), (0.0, 1.0), (-0.5, 0.5), (3.0, 7.0)]
    O = rng.uniform(-2.0, 8.0, (T, 4))  # partly outside the ranges: clipped
    R = rng.normal(size=T)
    kw = dict(alpha_v=0.1, gamma=0.9, sigma_c=0.8, sigma_min=0.05, low=-1.0, high=1.5)
    mn = MinimalActorCritic(ranges, resolutions, n_tilings, alpha_w=0.03, lambda_=lam, seed=seed % 1000, **kw)
    acts = mn.run(O, R)
    X, n = reference_indices(O, ranges, resolutions, n_tilings)
    assert mn.n_features == n
    W_ref, a_ref = dense_reference(
        n,
        X,
        R,
        normal_array(seed_state(seed % 1000), 2 * T),
        A=2,
        alpha_mu=0.03,
        alpha_sigma=0.03,
        lambda_v=lam,
        lambda_w=lam,
        replacing_critic=False,
        mean_score=False,
        sigma_2013=False,
        hold=1,
        threshold=1e-8,
        **kw,
    )
    assert np.abs(mn.W - W_ref[-1]).max() <= 1e-9 * max(1.0, np.abs(W_ref[-1]).max())
    assert np.allclose(acts, a_ref, rtol=1e-9, atol=1e-9)


def test_matches_actor_critic_run_on_the_2011_configuration():
    """The benchmarked configuration: same actions and weights to 1e-9, the same trace support. (The trace
    values differ in the last bits: ActorCritic keeps them lazily scaled, ``val * scale``.)"""
    tiles = pilarski2011_tiles()
    T = 3000
    O = smooth_stream(T)
    O[1500:] += np.random.default_rng(1).normal(0.0, 0.05, (T - 1500, 4))  # then noisy, out of [0, 1] at times
    R = np.where(np.abs(O[:, 0] - O[:, 1]) < 0.1, 1.0, -0.5)
    ac = pilarski2011_learner(tiles, seed=7)
    mn = MinimalActorCritic.like(ac)
    a_ours, a_min = ac.run(O, R), mn.run(O, R)
    assert np.abs(a_ours).max() > 100  # the actions are drawn with sigma ~ 1023, so a slip would show
    assert np.allclose(a_ours, a_min, rtol=1e-9, atol=1e-9)
    assert np.abs(ac.W - mn.W).max() <= 1e-9 * np.abs(ac.W).max()
    n = int(mn.n[0])
    assert sorted(mn.idx[:n]) == sorted(ac.trace.idx[: len(ac.trace)])


def test_matches_dense_actor_critic():
    """DenseActorCritic draws its normals from numpy's generator: given the loop's (xoshiro256**) draws instead,
    the same actions and weights to 1e-9. It never prunes its traces; the loop drops entries below 1e-8."""
    ranges = [(0.0, 1.0)] * 4
    tc = TileCoder(ranges, [Tiling((0, 1, 2, 3), n, 3) for n in (2, 3)])
    T = 300
    O, R = smooth_stream(T), np.sin(0.05 * np.arange(T))
    kw = dict(alpha_v=0.1 / 7, alpha_w=0.01 / 7, gamma=0.99, lambda_=0.3, sigma_c=5.0, sigma_min=1.0)
    mn = MinimalActorCritic(ranges, (2, 3), 3, low=-8.0, high=8.0, seed=3, **kw)

    class Xoshiro:
        state = seed_state(3)

        def normal(self, mu, sigma):
            return mu + sigma * normal_array(self.state, len(mu))

    dense = DenseActorCritic(tc, 2, low=-8.0, high=8.0, **kw)
    dense.rng = Xoshiro()
    a_dense = np.array([dense.start(O[0])] + [dense.step(R[t], O[t]) for t in range(1, T)])
    a_min = mn.run(O, R)
    assert np.allclose(a_min, a_dense, rtol=1e-9, atol=1e-9)
    W_dense = np.column_stack([dense.v, dense.wm[0], dense.ws[0], dense.wm[1], dense.ws[1]])
    assert np.abs(mn.W - W_dense).max() <= 1e-9 * np.abs(W_dense).max()


def test_full_traces_grow_and_the_replay_goes_on():
    ranges = [(0.0, 1.0)] * 4
    kw = dict(alpha_v=0.01, alpha_w=0.001, gamma=0.99, lambda_=0.9, sigma_c=3.0, sigma_min=0.5, low=-5.0, high=5.0)
    O = np.random.default_rng(2).random((400, 4))  # jumpy: many new features a step, long-lived trace rows
    R = np.ones(400)
    small, big = (MinimalActorCritic(ranges, (3, 4), 2, capacity=c, **kw) for c in (8, 100_000))
    a_small = np.concatenate([small.run(O[:150], R[:150]), small.run(O[150:], R[150:])])  # and resumed
    assert small.idx.shape[0] > 8
    assert np.array_equal(a_small, big.run(O, R))
    assert np.array_equal(small.W, big.W)


def test_other_configurations_are_refused():
    tiles = pilarski2011_tiles()
    kw = dict(alpha_v=0.1, alpha_mu=0.01, gamma=0.99, lambda_v=0.3, lambda_w=0.3)
    with pytest.raises(ValueError, match="only the 2011 configuration"):
        MinimalActorCritic.like(ActorCritic(tiles, 2, critic_trace="replacing", **kw))
    with pytest.raises(ValueError, match="only the 2011 configuration"):
        MinimalActorCritic.like(ActorCritic(pilarski2011_tiles(memory_size=1000), 2, **kw))
    with pytest.raises(ValueError, match="ranges must be 4"):
        MinimalActorCritic(
            [(0.0, 1.0)] * 3,
            alpha_v=0.1,
            alpha_w=0.01,
            gamma=0.9,
            lambda_=0.3,
            sigma_c=1.0,
            sigma_min=0.1,
            low=-1.0,
            high=1.0,
        )
