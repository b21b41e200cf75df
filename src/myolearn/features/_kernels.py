"""Compiled tile-coding kernels.

These functions are the single source of truth for turning an observation
into active feature indices. The Python :class:`~myolearn.features.TileCoder`,
its batch path and the learners' fused step kernels all call
:func:`tile_code`, so every path gives identical indices.

Status codes returned by :func:`tile_code` (0 means success):

* ``-(j + 1)``: input ``j`` is NaN or infinite;
* ``-(n_inputs + j + 1)``: integer input ``j`` is not an integer in
  ``[0, n_values)``.

Nothing is written to ``out`` or to the clip counters unless the whole
observation is valid.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._intrinsics import load_tuple

_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)


@njit(cache=True, inline="always")
def mix64(z):
    """SplitMix64 finaliser: a fixed 64-bit mixing function (uint64 -> uint64)."""
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@njit(cache=True, inline="always")
def hash_tile(seed, tiling, flat, memory):
    """Deterministic hash of (tiling number, flat tile index) into [0, memory).

    Pure 64-bit integer arithmetic, so the result is the same in every process
    and on every platform (unlike Python's salted ``hash``).
    """
    h = mix64(np.uint64(seed) ^ (np.uint64(tiling) * _GOLDEN))
    h = mix64(h ^ np.uint64(flat))
    return np.int64(h % np.uint64(memory))


@njit(cache=True, inline="always")
def tile_code_dense(obs, lo, inv_span, t_res, t_shift, t_stride, t_base, memory, bias_index, seed, u,
                    clip_counts, axes, out):
    """:func:`tile_code` for a coder whose every tiling covers the continuous inputs ``0 .. d-1`` in order,
    ``d = len(axes)`` (a compile-time constant): the same arithmetic and status codes, without the per-axis
    lookups of the input number and of its kind (which LLVM vectorised into gathers)."""
    d = len(axes)  # obs has d entries (every caller checks its shape)
    for j in range(d):
        if not np.isfinite(obs[j]):
            return -(j + 1)
    for j in range(d):
        x = (obs[j] - lo[j]) * inv_span[j]
        if x < 0.0:
            x = 0.0
            clip_counts[j] += 1
        elif x > 1.0:
            x = 1.0
            clip_counts[j] += 1
        u[j] = x
    uu = load_tuple(u, axes)  # in registers: array entries would be reloaded after every store to out
    n_tilings = t_res.shape[0]
    for t in range(n_tilings):
        res = t_res[t]
        fres = np.float64(res)
        flat = np.int64(0)
        for a in range(d):
            c = np.int64(uu[a] * fres + t_shift[t, a])
            if c >= res:
                c = res - 1
            flat += c * t_stride[t, a]
        if memory > 0:
            out[t] = hash_tile(seed, t, flat, memory)
        else:
            out[t] = t_base[t] + flat
    if bias_index >= 0:
        out[n_tilings] = bias_index
    return 0


@njit(cache=True, inline="always")
def tile_code(
    obs,
    lo,
    inv_span,
    n_values,
    t_inputs,
    t_ndim,
    t_res,
    t_shift,
    t_stride,
    t_base,
    memory,
    bias_index,
    seed,
    u,
    clip_counts,
    axes,
    out,
):
    """Write the active feature indices of ``obs`` into ``out``.

    Parameters (all arrays are owned by the TileCoder):
    obs : float64[d] raw observation.
    lo, inv_span : float64[d] normalisation, ``u = (obs - lo) * inv_span``.
    n_values : int64[d], 0 for a continuous input, K > 0 for an integer input
        taking values 0..K-1.
    t_inputs, t_shift, t_stride : [T, dmax] per tiling: input numbers, offset
        (in tile widths) and flat-index stride of each axis.
    t_ndim, t_res, t_base : [T] number of axes, resolution N and first index.
    memory : hashed memory size, or 0 for no hashing.
    bias_index : index of the always-active unit, or -1 for none.
    u : float64[d] scratch. clip_counts : int64[d] incremented per clipped input.
    axes : a tuple: ``(0,) * d`` when every tiling covers inputs ``0 .. d-1`` in order and no input is an
        integer (:func:`tile_code_dense` then does the work, unrolled over the d inputs), else ``()``.
        Its length is a compile-time constant, so numba compiles the path for it alone.
    out : int64[T + (bias_index >= 0)] receives the indices.
    """
    if len(axes) > 0:
        return tile_code_dense(obs, lo, inv_span, t_res, t_shift, t_stride, t_base, memory, bias_index, seed,
                               u, clip_counts, axes, out)
    d = obs.shape[0]
    # 1. validate everything before writing anything
    for j in range(d):
        v = obs[j]
        if not np.isfinite(v):
            return -(j + 1)
        k = n_values[j]
        if k > 0:
            iv = np.int64(v)
            if iv != v or iv < 0 or iv >= k:
                return -(d + j + 1)
    # 2. normalise, clip and count
    for j in range(d):
        v = obs[j]
        if n_values[j] > 0:
            u[j] = v
        else:
            x = (v - lo[j]) * inv_span[j]
            if x < 0.0:
                x = 0.0
                clip_counts[j] += 1
            elif x > 1.0:
                x = 1.0
                clip_counts[j] += 1
            u[j] = x
    # 3. one active tile per tiling. u * N + shift >= 0, so truncation is floor.
    n_tilings = t_ndim.shape[0]
    for t in range(n_tilings):
        res = t_res[t]
        fres = np.float64(res)
        flat = np.int64(0)
        for a in range(t_ndim[t]):
            j = t_inputs[t, a]
            if n_values[j] > 0:
                c = np.int64(u[j])
            else:
                c = np.int64(u[j] * fres + t_shift[t, a])
                if c >= res:
                    c = res - 1
            flat += c * t_stride[t, a]
        if memory > 0:
            out[t] = hash_tile(seed, t, flat, memory)
        else:
            out[t] = t_base[t] + flat
    if bias_index >= 0:
        out[n_tilings] = bias_index
    return 0


@njit(cache=True)
def tile_code_batch(
    X,
    lo,
    inv_span,
    n_values,
    t_inputs,
    t_ndim,
    t_res,
    t_shift,
    t_stride,
    t_base,
    memory,
    bias_index,
    seed,
    u,
    clip_counts,
    axes,
    out,
):
    """Row-by-row :func:`tile_code` over ``X[T, d]`` into ``out[T, m]``.

    Returns ``(row, status)``: ``(-1, 0)`` on success, otherwise the first bad
    row and its status code (rows before it are written).
    """
    for i in range(X.shape[0]):
        s = tile_code(
            X[i], lo, inv_span, n_values, t_inputs, t_ndim, t_res, t_shift,
            t_stride, t_base, memory, bias_index, seed, u, clip_counts, axes, out[i],
        )
        if s != 0:
            return i, s
    return -1, 0
