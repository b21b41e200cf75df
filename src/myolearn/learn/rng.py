"""A small, checkpointable random generator for compiled kernels.

xoshiro256** (Blackman and Vigna 2018) with a 4 x uint64 state held in a
NumPy array, seeded through SplitMix64. Normal deviates use the Box-Muller
transform on two 53-bit uniforms (one deviate per call, no cached second
value, so the state array is the whole generator state). Because the state
is a plain array it is saved in checkpoints, and the step-by-step and the
compiled whole-recording paths draw exactly the same numbers.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["seed_state", "next_u64", "uniform", "normal", "normal_array"]

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_TWO_PI = 2.0 * np.pi
_INV53 = 1.0 / 9007199254740992.0  # 2**-53


def seed_state(seed: int) -> np.ndarray:
    """A fresh xoshiro256** state (uint64[4]) from an integer seed, via SplitMix64."""
    mask = (1 << 64) - 1
    z = int(seed) & mask
    out = []
    for _ in range(4):
        z = (z + 0x9E3779B97F4A7C15) & mask
        y = z
        y = ((y ^ (y >> 30)) * 0xBF58476D1CE4E5B9) & mask
        y = ((y ^ (y >> 27)) * 0x94D049BB133111EB) & mask
        out.append(y ^ (y >> 31))
    if not any(out):  # the all-zero state is the one forbidden state
        out[0] = 1
    return np.array(out, dtype=np.uint64)


@njit(cache=True, inline="always")
def _rotl(x, k):
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@njit(cache=True)
def next_u64(s):
    """Advance the state ``s`` (uint64[4]) in place and return the next uint64."""
    result = _rotl(s[1] * np.uint64(5), 7) * np.uint64(9)
    t = s[1] << np.uint64(17)
    s[2] ^= s[0]
    s[3] ^= s[1]
    s[1] ^= s[2]
    s[0] ^= s[3]
    s[2] ^= t
    s[3] = _rotl(s[3], 45)
    return result


@njit(cache=True)
def uniform(s):
    """A uniform float64 in [0, 1) with 53 random bits."""
    return np.float64(next_u64(s) >> np.uint64(11)) * _INV53


@njit(cache=True)
def normal(s):
    """A standard normal deviate (Box-Muller; one deviate per call)."""
    u1 = 1.0 - uniform(s)  # in (0, 1], so log is finite
    u2 = uniform(s)
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(_TWO_PI * u2)


@njit(cache=True)
def normal_array(s, n):
    """``n`` standard normal deviates (for tests and batch use)."""
    out = np.empty(n)
    for i in range(n):
        out[i] = normal(s)
    return out
