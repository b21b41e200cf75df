"""The benchmarks' dense baseline does the learner's arithmetic: held to the dense reference."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from myolearn.bench.baselines import DenseActorCritic
from myolearn.features import TileCoder, Tiling
from reference import actor_critic as dense_reference


@given(st.integers(0, 2**31), st.integers(2, 30), st.integers(1, 2))
def test_dense_actor_critic_equals_the_reference(seed, T, A):
    tc = TileCoder([(0, 1), (0, 1)], [Tiling((0, 1), 3, 2)])
    rng = np.random.default_rng(seed)
    O, R = rng.random((T, 2)), rng.normal(size=T)
    dense = DenseActorCritic(
        tc,
        A,
        alpha_v=0.1,
        alpha_w=0.05,
        gamma=0.9,
        lambda_=0.6,
        sigma_c=0.8,
        sigma_min=0.05,
        low=-1.0,
        high=1.5,
        seed=seed,
    )
    acts = [dense.start(O[0])] + [dense.step(R[t], O[t]) for t in range(1, T)]
    normals = np.random.default_rng(seed).standard_normal(A * T)  # what rng.normal(mu, sigma) drew, in order
    W, a_ref = dense_reference(
        tc.n_features,
        tc.indices_batch(O),
        R,
        normals,
        A=A,
        alpha_v=0.1,
        alpha_mu=0.05,
        alpha_sigma=0.05,
        gamma=0.9,
        lambda_v=0.6,
        lambda_w=0.6,
        replacing_critic=False,
        mean_score=False,
        sigma_2013=False,
        sigma_c=0.8,
        sigma_min=0.05,
        low=-1.0,
        high=1.5,
        hold=1,
        decay_uses_gamma=True,
        threshold=0.0,
    )
    assert np.allclose(dense.v, W[-1][:, 0], rtol=1e-12, atol=1e-12)
    assert np.allclose(dense.wm.T, W[-1][:, 1::2], rtol=1e-12, atol=1e-12)
    assert np.allclose(dense.ws.T, W[-1][:, 2::2], rtol=1e-12, atol=1e-12)
    assert np.allclose(acts, a_ref, rtol=1e-12, atol=1e-12)
