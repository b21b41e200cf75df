"""TD(lambda) and true online TD(lambda): analytic values and the dense reference."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from myolearn.features import TileCoder, Tiling
from myolearn.learn import TDLambda, TrueOnlineTDLambda
from reference import td_lambda, true_online_td

N = 30
THR = 1e-8  # the learners' default pruning threshold, mirrored by the dense reference
# decays away from values that land exactly on the threshold (where rounding decides)
lams = st.one_of(st.just(0.0), st.just(1.0), st.floats(0.05, 0.999))
feats = st.lists(st.integers(0, N - 1), min_size=3, max_size=3)


@st.composite
def streams(draw):
    T = draw(st.integers(2, 40))
    X = [draw(feats) for _ in range(T)]
    C = draw(st.lists(st.floats(-5, 5), min_size=T - 1, max_size=T - 1))
    G = draw(st.lists(st.sampled_from([0.0, 0.5, 0.9, 1.0]), min_size=T - 1, max_size=T - 1))
    return X, C, G


@given(streams(), lams, st.booleans(), st.booleans())
def test_td_matches_dense(stream, lam, replacing, with_gamma):
    X, C, G = stream
    td = TDLambda(
        N,
        alpha=0.05,
        gamma=0.9,
        lambda_=lam,
        trace="replacing" if replacing else "accumulating",
        trace_form="gamma_lambda" if with_gamma else "lambda",
    )
    ref = td_lambda(
        N, X, C, G, alpha=0.05, lam=lam, gamma0=0.9, replacing=replacing, decay_uses_gamma=with_gamma, threshold=THR
    )
    for t in range(len(X) - 1):
        td.update(np.array(X[t]), C[t], np.array(X[t + 1]), gamma=G[t])
        assert np.abs(td.w - ref[t]).max() <= 1e-9


@given(streams(), lams)
def test_true_online_matches_dense(stream, lam):
    X, C, G = stream
    to = TrueOnlineTDLambda(N, alpha=0.05, gamma=0.9, lambda_=lam)
    ref = true_online_td(N, X, C, G, alpha=0.05, lam=lam, gamma0=0.9, threshold=THR)
    for t in range(len(X) - 1):
        to.update(X[t], C[t], X[t + 1], gamma=G[t])
        assert np.abs(to.w - ref[t]).max() <= 1e-9


@pytest.mark.parametrize("cls", [TDLambda, TrueOnlineTDLambda])
def test_constant_cumulant_converges_to_c_over_one_minus_gamma(cls):
    """A constant cumulant c has the return c / (1 - gamma) everywhere: 2 / 0.1 = 20."""
    tc = TileCoder([(0, 1)], [Tiling((0,), 4, 4)])
    learner = cls(tc.n_features, alpha=0.1 / tc.n_active, gamma=0.9, lambda_=0.7)
    rng = np.random.default_rng(0)
    x = tc.indices([rng.random()])
    for _ in range(6000):
        xn = tc.indices([rng.random()])
        learner.update(x, 2.0, xn)
        x = xn
    for u in (0.05, 0.5, 0.95):
        assert learner.predict(tc.indices([u])) == pytest.approx(20.0, rel=0.02)
        assert learner.normalized_prediction(tc.indices([u])) == pytest.approx(2.0, rel=0.02)


@pytest.mark.parametrize(
    "cls,kw", [(TDLambda, {"trace": "accumulating"}), (TDLambda, {"trace": "replacing"}), (TrueOnlineTDLambda, {})]
)
def test_random_walk_true_values(cls, kw):
    """Sutton and Barto's 5-state random walk: V(i) = i / 6, terminating with gamma = 0."""
    learner = cls(6, alpha=0.02, gamma=1.0, lambda_=0.8, **kw)
    rng = np.random.default_rng(1)
    for _ in range(4000):
        s = 3
        while True:
            s2 = s + (1 if rng.random() < 0.5 else -1)
            if s2 in (0, 6):
                learner.update([s - 1], 1.0 if s2 == 6 else 0.0, [5], gamma=0.0)  # [5]: unused terminal feature
                break
            learner.update([s - 1], 0.0, [s2 - 1])
            s = s2
    v = np.array([learner.predict([i]) for i in range(5)])
    assert np.abs(v - np.arange(1, 6) / 6).max() < 0.06


def test_bad_inputs_leave_weights_untouched():
    td = TDLambda(10, alpha=0.1, gamma=0.9, lambda_=0.5)
    td.update([1, 2], 1.0, [3, 4])
    before = td.get_state()
    with pytest.raises(ValueError, match="cumulant is not finite"):
        td.update([1, 2], np.nan, [3, 4])
    with pytest.raises(ValueError, match="gamma must be in"):
        td.update([1, 2], 1.0, [3, 4], gamma=1.5)
    with pytest.raises(IndexError, match="outside"):
        td.update([1, 10], 1.0, [3, 4])
    with pytest.raises(ValueError, match="integer"):
        td.update(np.array([1.5, 2.0]), 1.0, [3, 4])
    after = td.get_state()
    assert all(np.array_equal(before[k], after[k]) for k in before)
    with pytest.raises(ValueError, match="lambda_"):
        TDLambda(10, alpha=0.1, gamma=0.9, lambda_=1.2)


def test_learn_batch_equals_updates():
    """A consistency check, not a reference: the batch and step paths share one kernel (the references are the
    dense reference (reference.py) and the random walk's true values)."""
    rng = np.random.default_rng(3)
    X = rng.integers(0, 50, size=(300, 4))
    c = rng.normal(size=299)
    a = TDLambda(50, alpha=0.03, gamma=0.95, lambda_=0.9)
    b = TDLambda(50, alpha=0.03, gamma=0.95, lambda_=0.9)
    P = a.learn_batch(X, c)
    for t in range(299):
        assert P[t] == b.predict(X[t])
        b.update(X[t], c[t], X[t + 1])
    assert np.array_equal(a.w, b.w)
    assert int(a.get_state()["steps"][0]) == 299
