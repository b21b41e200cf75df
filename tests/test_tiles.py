"""Tile coding: the papers' feature counts, an independent reference, hashing, validation."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from myolearn.features import RangeNormalizer, TileCoder, Tiling
from reference import tiles_unhashed


def pilarski2011():
    return TileCoder([(0, 1)] * 4, [Tiling((0, 1, 2, 3), n, 25) for n in (5, 8, 12, 20)])


def vasan():
    return TileCoder(
        [(0, 1), (-1, 1), (0, 3), (-1, 1)], [Tiling((0, 1, 2, 3), 10, 32)], integer_inputs={2: 3}, memory_size=8192
    )


def test_pilarski2011_feature_counts():
    """Paper: 25 tilings at N = 5, 8, 12, 20 over 4 inputs plus a baseline unit: 4,636,426 features, 101 active."""
    tc = pilarski2011()
    assert tc.n_features == 4_636_426
    assert tc.n_active == 101
    x = tc.indices([0.3, 0.9, 0.0, 1.0])
    assert len(x) == 101 and len(set(x.tolist())) == 101
    assert x[-1] == tc.n_features - 1  # the bias unit
    assert x.min() >= 0 and x.max() < tc.n_features


def test_vasan_hashed_counts():
    """Paper: 32 tilings, N = 10, hashed into 8192, plus the bias: m = 33."""
    tc = vasan()
    assert tc.n_active == 33
    assert tc.n_features == 8193
    x = tc.indices([0.4, 0.2, 1, -0.5])
    assert len(x) == 33 and x[-1] == 8192 and x[:-1].max() < 8192


@given(st.lists(st.floats(0, 1), min_size=3, max_size=3), st.sampled_from(["asymmetric", "uniform"]))
def test_unhashed_matches_reference(u, offsets):
    tc = TileCoder([(0, 1)] * 3, [Tiling((0, 1, 2), 4, 5), Tiling((0, 1, 2), 7, 3)], offsets=offsets)
    expect = tiles_unhashed(u, 4, 5, 0, offsets) + tiles_unhashed(u, 7, 3, 5 * 4**3, offsets)
    assert tc.indices(u)[:-1].tolist() == expect
    assert tc.n_features == 5 * 4**3 + 3 * 7**3 + 1


def test_ranges_normalise():
    tc = TileCoder([(-2, 2), (10, 20)], [Tiling((0, 1), 6, 4)])
    ref = TileCoder([(0, 1), (0, 1)], [Tiling((0, 1), 6, 4)])
    assert np.array_equal(tc.indices([1.0, 12.5]), ref.indices([0.75, 0.25]))


def test_generalisation():
    """Nearby points share most tiles, distant ones only the bias."""
    tc = pilarski2011()
    a = set(tc.indices([0.5, 0.5, 0.5, 0.5]).tolist())
    b = set(tc.indices([0.505, 0.5, 0.5, 0.5]).tolist())
    c = set(tc.indices([0.0, 0.0, 0.0, 0.0]).tolist())
    assert len(a & b) > 80
    assert a & c == {tc.n_features - 1}


def test_subset_tilings_ignore_other_inputs():
    tc = TileCoder([(0, 1)] * 3, [Tiling((0,), 10, 4), Tiling((1, 2), 5, 2)])
    x1 = tc.indices([0.31, 0.2, 0.9])
    x2 = tc.indices([0.31, 0.7, 0.1])
    assert np.array_equal(x1[:4], x2[:4])  # group 0 sees input 0 only
    assert not np.array_equal(x1[4:6], x2[4:6])
    assert tc.n_features == 4 * 10 + 2 * 25 + 1


def test_integer_input_no_generalisation():
    tc = TileCoder([(0, 1), (0, 0)], [Tiling((0, 1), 8, 4)], integer_inputs={1: 3})
    assert tc.n_features == 4 * 8 * 3 + 1
    per_class = [set(tc.indices([0.5, k]).tolist()[:-1]) for k in range(3)]
    for i in range(3):
        for j in range(i + 1, 3):
            assert not per_class[i] & per_class[j]
    with pytest.raises(ValueError, match="integer input 1"):
        tc.indices([0.5, 3])
    with pytest.raises(ValueError, match="integer input 1"):
        tc.indices([0.5, 1.5])


def test_clipping_is_counted():
    tc = TileCoder([(0, 1)] * 2, [Tiling((0, 1), 5, 2)])
    inside = tc.indices([1.0, 0.0]).copy()
    assert np.array_equal(tc.indices([7.0, -3.0]), inside)
    assert tc.clip_counts.tolist() == [1, 1]
    tc.indices([0.5, 2.0])
    assert tc.clip_counts.tolist() == [1, 2]


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_raises_naming_input(bad):
    tc = pilarski2011()
    out = np.full(tc.n_active, -7, dtype=np.int64)
    with pytest.raises(ValueError, match="input 2 is not finite"):
        tc.indices([0.1, 0.2, bad, 0.3], out=out)
    assert (out == -7).all()  # nothing written
    assert tc.clip_counts.sum() == 0
    with pytest.raises(ValueError, match="input 1 in row 3 is not finite"):
        tc.indices_batch(np.array([[0.1] * 4] * 3 + [[0.1, bad, 0.1, 0.1]]))


def test_shape_errors():
    tc = pilarski2011()
    with pytest.raises(ValueError, match=r"shape \(4,\)"):
        tc.indices([0.1, 0.2])
    with pytest.raises(ValueError, match="range of input 1"):
        TileCoder([(0, 1), (1, 1)], [Tiling((0, 1), 2, 1)])
    with pytest.raises(ValueError, match="names input 3"):
        TileCoder([(0, 1)] * 2, [Tiling((0, 3), 2, 1)])


@given(st.lists(st.lists(st.floats(-0.5, 1.5), min_size=4, max_size=4), min_size=1, max_size=30))
def test_batch_equals_single(rows):
    """A consistency check, not a reference: both paths share one kernel (the reference is
    test_unhashed_matches_reference and test_hash_matches_independent_formula)."""
    for tc in (pilarski2011(), TileCoder([(0, 1)] * 4, [Tiling((0, 1, 2, 3), 10, 32)], memory_size=8192)):
        X = np.array(rows)
        B = tc.indices_batch(X)
        S = np.array([tc.indices(r) for r in X])
        assert np.array_equal(B, S)


def _mix(z):
    m = (1 << 64) - 1
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & m
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & m
    return z ^ (z >> 31)


def test_hash_matches_independent_formula():
    """The hashed index is SplitMix64 of (seed, tiling, flat tile), computed here in pure Python."""
    tc = TileCoder([(0, 1)] * 2, [Tiling((0, 1), 10, 3)], memory_size=1000, hash_seed=12345)
    u = [0.37, 0.81]
    mask = (1 << 64) - 1
    expect = []
    for t, index in enumerate(tiles_unhashed(u, 10, 3, 0)):
        flat = index - t * 10**2  # the tile's number within its tiling
        h = _mix(12345 ^ ((t * 0x9E3779B97F4A7C15) & mask))
        expect.append(_mix(h ^ flat) % 1000)
    assert tc.indices(u)[:-1].tolist() == expect


def test_hash_identical_across_processes():
    """Two interpreters with different string-hash seeds give the same indices as this one.

    The subprocesses get a bare environment (no inherited hash seed) with ``PYTHONPATH`` on the tree
    under test (the ``src`` this process imported ``myolearn`` from), and say which file they imported:
    the tree under test, never whatever copy of the package happens to be installed."""
    import myolearn

    src = str(Path(myolearn.__file__).resolve().parents[1])
    code = (
        "import myolearn; from myolearn.features import TileCoder, Tiling;"
        "tc=TileCoder([(0,1)]*4,[Tiling((0,1,2,3),10,32)],memory_size=8192);"
        "print(myolearn.__file__); print(tc.indices([0.1,0.5,0.9,0.3]).tolist())"
    )
    outs = {
        subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            check=True,
            env={"PYTHONHASHSEED": str(seed), "PATH": "", "PYTHONPATH": src},
        ).stdout
        for seed in (1, 2)
    }
    assert len(outs) == 1
    where, indices = outs.pop().strip().splitlines()
    assert Path(where).resolve() == Path(myolearn.__file__).resolve()
    tc = TileCoder([(0, 1)] * 4, [Tiling((0, 1, 2, 3), 10, 32)], memory_size=8192)
    assert indices == str(tc.indices([0.1, 0.5, 0.9, 0.3]).tolist())


def test_config_round_trip():
    tc = vasan()
    tc2 = TileCoder.from_config(tc.config())
    assert np.array_equal(tc.indices([0.2, 0.3, 2, 0.1]), tc2.indices([0.2, 0.3, 2, 0.1]))


def test_range_normalizer():
    n = RangeNormalizer([(0, 10), (-1, 1)])
    assert np.allclose(n([5, 0]), [0.5, 0.5])
    assert np.allclose(n([[20, -3], [0, 1]]), [[1, 0], [0, 1]])
    assert n.clip_counts.tolist() == [1, 1]
    with pytest.raises(ValueError, match="input 1 is not finite"):
        n([1.0, np.nan])


# ---------------------------------------------------------------------------------------- the unrolled path
# A coder whose every tiling covers all inputs in order, none of them an integer (``dense_layout``), takes the
# kernel's unrolled path; any other coder the general one. Both are checked against a pure-Python reference
# of the documented scheme, and against each other: the same coder with its inputs listed in reverse order
# (so the general path) gives the same indices for the reversed observation.
_RANGES = [(0.0, 1.0), (-2.0, 2.0), (0.0, 0.5), (-1.0, 3.0)]  # power-of-two spans: 1 / span is exact


def _reference(ranges, groups, obs, integer=None, memory=None, seed=0, bias=True, offsets="asymmetric"):
    """Active indices by the module docstring's definition, in Python integers and floats."""
    integer = integer or {}
    mask = (1 << 64) - 1
    out, base, row = [], 0, 0
    for inputs, n, n_til in groups:
        sizes = [integer.get(j, n) for j in inputs]
        per = int(np.prod(sizes))
        for t in range(n_til):
            flat, stride = 0, 1
            for a, j in enumerate(inputs):
                if j in integer:
                    c = int(obs[j])
                else:
                    lo, hi = ranges[j]
                    u = min(max((obs[j] - lo) / (hi - lo), 0.0), 1.0)
                    shift = t / n_til if offsets == "uniform" else ((t * (2 * a + 1)) % n_til) / n_til
                    c = min(int(np.floor(u * n + shift)), n - 1)
                flat += c * stride
                stride *= sizes[a]
            if memory:
                h = _mix(seed ^ ((row * 0x9E3779B97F4A7C15) & mask))
                out.append(_mix(h ^ flat) % memory)
            else:
                out.append(base + t * per + flat)
            row += 1
        base += n_til * per
    if bias:
        out.append(memory if memory else base)
    return out


_coord = st.floats(-5.0, 5.0, allow_nan=False)  # beyond every range in _RANGES on both sides


@given(
    st.integers(1, 4),
    st.lists(st.tuples(st.integers(1, 9), st.integers(1, 12)), min_size=1, max_size=3),
    st.lists(_coord, min_size=4, max_size=4),
    st.sampled_from([None, 1, 97, 8192]),
    st.booleans(),
    st.sampled_from(["asymmetric", "uniform"]),
    st.integers(0, 2**63 - 1),
)
def test_unrolled_path_matches_reference_and_general_path(d, groups, obs, memory, bias, offsets, seed):
    """Random coders over all inputs in order, observations inside and outside their ranges, with and without
    hashing: the unrolled path's indices equal the reference and the general path's (reversed inputs)."""
    ranges = _RANGES[:d]
    obs = np.array(obs[:d])
    kw = dict(memory_size=memory, bias=bias, offsets=offsets, hash_seed=seed)
    fast = TileCoder(ranges, [Tiling(tuple(range(d)), n, k) for n, k in groups], **kw)
    rev = TileCoder(ranges[::-1], [Tiling(tuple(range(d))[::-1], n, k) for n, k in groups], **kw)
    assert fast.dense_layout
    assert rev.dense_layout == (d == 1)  # one input: its reversal is itself
    expect = _reference(
        ranges, [(tuple(range(d)), n, k) for n, k in groups], obs, memory=memory, seed=seed, bias=bias, offsets=offsets
    )
    assert fast.indices(obs).tolist() == expect
    assert rev.indices(obs[::-1].copy()).tolist() == expect
    assert fast.indices_batch(obs[None, :]).tolist() == [expect]
    lo, hi = np.array(ranges).T
    clipped = ((obs < lo) | (obs > hi)).astype(int)
    assert fast.clip_counts.tolist() == (2 * clipped).tolist()  # indices and indices_batch each counted it
    assert rev.clip_counts.tolist() == clipped[::-1].tolist()


@given(
    st.lists(_coord, min_size=3, max_size=3),
    st.integers(0, 2),
    st.sampled_from([None, 512]),
    st.integers(1, 8),
)
def test_general_path_integer_inputs_match_reference(obs, k, memory, n):
    """Integer inputs (which take the general path) pick a tile by their value, beside clipped continuous ones."""
    groups = [((0, 1, 2, 3), n, 4), ((3, 0), n + 1, 3), ((2,), 2, 1)]
    tc = TileCoder(_RANGES, [Tiling(*g) for g in groups], integer_inputs={3: 3}, memory_size=memory, hash_seed=7)
    assert not tc.dense_layout
    x = np.array([*obs, float(k)])
    assert tc.indices(x).tolist() == _reference(_RANGES, groups, x, integer={3: 3}, memory=memory, seed=7)


def test_dense_layout_only_for_all_inputs_in_order():
    assert pilarski2011().dense_layout
    assert not vasan().dense_layout  # an integer input
    assert not TileCoder([(0, 1)] * 3, [Tiling((0, 1, 2), 4, 2), Tiling((0, 1), 4, 2)]).dense_layout
    assert not TileCoder([(0, 1)] * 2, [Tiling((1, 0), 4, 2)]).dense_layout


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_unrolled_and_general_path_name_the_same_bad_input(bad):
    """A non-finite input is reported by number on either path, and nothing is written or counted."""
    fast = TileCoder(_RANGES, [Tiling((0, 1, 2, 3), 4, 3)])
    rev = TileCoder(_RANGES[::-1], [Tiling((3, 2, 1, 0), 4, 3)])
    for tc, j in ((fast, 2), (rev, 1)):
        obs = np.array([9.0, 0.1, 0.2, -9.0])
        obs[j] = bad
        out = np.full(tc.n_active, -7, dtype=np.int64)
        with pytest.raises(ValueError, match=f"input {j} is not finite"):
            tc.indices(obs, out=out)
        assert (out == -7).all() and tc.clip_counts.sum() == 0
