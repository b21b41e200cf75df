"""Sparse traces against dense traces over random streams (hypothesis)."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from myolearn.learn.traces import ACCUMULATING, REPLACING, SparseTrace, step_apply
from reference import dense

N = 40
# decays away from values that land exactly on the pruning threshold (where rounding decides)
decay = st.one_of(st.just(0.0), st.just(1.0), st.floats(0.05, 0.999))
streams = st.lists(st.lists(st.integers(0, N - 1), min_size=1, max_size=6), min_size=1, max_size=60)


@given(
    streams,
    st.lists(decay, min_size=3, max_size=3),
    st.lists(st.floats(-50, 50), min_size=3, max_size=3),
    st.lists(st.booleans(), min_size=3, max_size=3),
)
def test_step_matches_dense(xs, decays, scales, replacing):
    kinds = [REPLACING if r else ACCUMULATING for r in replacing]
    sp = SparseTrace(N, 3, capacity=2)  # small capacity: exercises growth
    e = np.zeros((N, 3))
    for x in xs:
        sp.step(x, decays, scales, kinds)
        e = e * np.array(decays)
        e[np.abs(e).max(axis=1) < sp.threshold] = 0.0  # the documented truncation, after the decay
        e = e + dense(x, N)[:, None] * np.array(scales)
        for k in range(3):
            if replacing[k]:
                e[:, k] = np.minimum(e[:, k], 1.0)
        assert np.abs(sp.to_dense() - e).max() <= 1e-9 * max(1.0, np.abs(e).max())


@given(streams, decay, decay, st.floats(-20, 20), st.booleans(), st.integers(1, 4))
def test_step_apply_matches_dense(xs, d0, d1, s1, replacing, G):
    """Fused lazy-decay trace step plus weight update equals dense e and W, up to the pruning."""
    decays = np.array([d0, d1])
    scales = np.array([1.0, s1])
    kinds = (REPLACING if replacing else ACCUMULATING, ACCUMULATING)
    group = np.array([i % 2 for i in range(G)], dtype=np.int64) if G != 2 else np.arange(2)
    ad = np.linspace(0.1, 0.5, G)
    sp = SparseTrace(N, 2, capacity=len(xs) * 6 + 8)
    W = np.zeros((N, G))
    e = np.zeros((N, 2))
    Wd = np.zeros((N, G))
    for x in xs:
        step_apply(
            sp.idx,
            sp.val,
            sp.scale,
            sp.n,
            sp.pos,
            np.array(x, dtype=np.int64),
            decays,
            scales,
            kinds,
            W,
            group,
            ad,
            1e-8,
        )
        e = e * decays + dense(x, N)[:, None] * scales
        if replacing:
            e[:, 0] = np.minimum(e[:, 0], 1.0)
        Wd += e[:, group] * ad
        e[np.abs(e).max(axis=1) < 1e-8] = 0.0  # the same truncation
        assert np.abs(sp.to_dense() - e).max() <= 1e-9 * max(1.0, np.abs(e).max())
        assert np.abs(W - Wd).max() <= 1e-9 * max(1.0, np.abs(Wd).max())
    n = len(sp)
    assert np.array_equal(np.sort(sp.idx[:n]), np.flatnonzero(np.abs(e).max(axis=1) > 0))
    assert (sp.pos[sp.idx[:n]] == np.arange(1, n + 1)).all()  # pos holds row + 1
    assert (np.delete(sp.pos, sp.idx[:n]) == 0).all()


def test_pruning_keeps_support_small():
    sp = SparseTrace(1000, 1)
    for t in range(500):
        sp.step([t % 1000], [0.5], [1.0], [ACCUMULATING])
    # 0.5**k < 1e-8 after 27 steps: only the most recent ~27 features survive
    assert 25 <= len(sp) <= 28


def test_state_round_trip_and_validation():
    sp = SparseTrace(10, 2)
    sp.step([1, 2, 2], [0.9, 0.9], [1.0, -3.0], [REPLACING, ACCUMULATING])
    sp2 = SparseTrace(10, 2)
    sp2.set_state(sp.get_state())
    assert np.array_equal(sp.to_dense(), sp2.to_dense())
    bad = sp.get_state()
    bad["trace_idx"] = np.array([1, 11])
    try:
        sp2.set_state(bad)
    except ValueError as e:
        assert "outside" in str(e)
    else:  # pragma: no cover
        raise AssertionError("expected ValueError")
