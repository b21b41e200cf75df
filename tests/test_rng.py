"""The kernels' random generator against an independent xoshiro256** and the normal distribution."""

from __future__ import annotations

import numpy as np
from scipy import stats

from myolearn.learn.rng import next_u64, normal_array, seed_state, uniform

MASK = (1 << 64) - 1


def _rotl(x, k):
    return ((x << k) | (x >> (64 - k))) & MASK


def _xoshiro_ref(s, n):
    """xoshiro256** from Blackman and Vigna's reference C code, in Python integers."""
    s = [int(v) for v in s]
    out = []
    for _ in range(n):
        out.append((_rotl((s[1] * 5) & MASK, 7) * 9) & MASK)
        t = (s[1] << 17) & MASK
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = _rotl(s[3], 45)
    return out


def test_first_output_by_hand():
    # state (1, 2, 3, 4): rotl(2 * 5, 7) * 9 = 1280 * 9
    s = np.array([1, 2, 3, 4], dtype=np.uint64)
    assert int(next_u64(s)) == 11520


def test_matches_reference_stream():
    s = seed_state(2024)
    ref = _xoshiro_ref(s, 1000)
    got = [int(next_u64(s)) for _ in range(1000)]
    assert got == ref


def test_seeding_is_deterministic_and_distinct():
    assert np.array_equal(seed_state(7), seed_state(7))
    assert not np.array_equal(seed_state(7), seed_state(8))
    assert seed_state(0).any()


def test_uniform_range():
    s = seed_state(1)
    u = np.array([uniform(s) for _ in range(20000)])
    assert u.min() >= 0 and u.max() < 1
    assert stats.kstest(u, "uniform").pvalue > 1e-4


def test_normal_distribution():
    z = normal_array(seed_state(99), 50000)
    assert abs(z.mean()) < 0.02 and abs(z.std() - 1) < 0.02
    assert stats.kstest(z, "norm").pvalue > 1e-4
    assert np.array_equal(z, normal_array(seed_state(99), 50000))
