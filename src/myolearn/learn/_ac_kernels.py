"""The continuous actor-critic's compiled kernels (Pilarski et al. 2011, 2013), behind ``ActorCritic``.

The conventions of :mod:`myolearn.learn._kernels` hold here (features as
active indices, one row-major weight matrix per learner, inputs validated
and results checked finite before anything is written, status codes); the
status codes and the shared helpers are that module's.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.experimental import structref
from numba.extending import intrinsic

from ..features._kernels import tile_code
from . import traces as tr
from ._kernels import BAD_REWARD, BAD_SHAPE, DIVERGED, NEED_GROW, OK, _dot_col
from .rng import normal

# --------------------------------------------------------------------------- continuous actor-critic
MEAN_PAPER = 0  # (a - mu) x, as the 2011 and 2013 papers write it
MEAN_SCORE = 1  # (a - mu) / sigma^2 x, the score of the Gaussian
SIGMA_2011 = 0  # [(a - mu)^2 / sigma^2 - 1] x
SIGMA_2013 = 1  # [(a - mu)^2 - sigma^2] x


# --------------------------------------------------------------------------- packed arguments
# Unboxing ~45 arguments costs ~2.5 us per call from Python, and CPython
# compiles calls with more than 30 arguments as *args calls, which numba can
# neither inline nor make cheap. So an ActorCritic's arrays and constants
# are three named tuples (ACTiles, ACArrays, ACScalars: each argument is
# named once, there) held by one StructRef (``ACArgs``, built by
# ActorCritic._bind), and the kernels take it as one argument. Its arrays
# are unowned views (no reference to their memory, see _unowned) and the
# field ``owner`` holds the arrays themselves: every read of an array in a
# step would otherwise cost an atomic increment and decrement of a reference
# count (ac_run spent ~14% of its time in NRT_incref/NRT_decref, measured
# with perf). Even so, each read of a field is two calls per array in it
# (numba's NRT_incref and NRT_decref are never inlined, and a null reference
# is checked inside them): ac_run therefore reads the fields once, before
# its loop (ac_parts), and its steps take the tuples with references known
# to be null, which costs no call (measured in docs/benchmarks.md). A field
# read out of compiled code into Python would hold dangling views, so
# ACArgs has no Python attribute accessors, and none may be added.
class ACTiles(NamedTuple):
    """The tile coder's part of an actor-critic step's arguments: ``TileCoder.kernel_args`` named, in its order
    (that of :func:`~myolearn.features._kernels.tile_code`'s parameters after ``obs``, documented there)."""

    lo: np.ndarray
    inv_span: np.ndarray
    n_values: np.ndarray
    t_inputs: np.ndarray
    t_ndim: np.ndarray
    t_res: np.ndarray
    t_shift: np.ndarray
    t_stride: np.ndarray
    t_base: np.ndarray
    memory: int
    bias_index: int
    seed: int
    u: np.ndarray
    clip_counts: np.ndarray
    axes: tuple


class ACArrays(NamedTuple):
    """An actor-critic's arrays, for A actions over m active features and K = 1 + 2 A columns (v, w_mu_0,
    w_sigma_0, w_mu_1, ...). The step reads and writes them in place."""

    W: np.ndarray  #: float64 (n_features, K): the weights
    x: np.ndarray  #: int64 (m,): active features of the current state
    xn: np.ndarray  #: int64 (m,): those of the new state (the tile coder writes them)
    mu: np.ndarray  #: float64 (A,): the actors' means at the current state
    sigma: np.ndarray  #: float64 (A,): their standard deviations
    a_raw: np.ndarray  #: float64 (A,): the drawn action, unclipped (what the gradients use)
    a_out: np.ndarray  #: float64 (A,): the action clipped into [a_low, a_high] (what is sent)
    a_low: np.ndarray  #: float64 (A,): the actuator range's low end
    a_high: np.ndarray  #: float64 (A,): and its high end
    istate: np.ndarray  #: int64 (3,): [steps left to hold the action, started flag, steps]
    fstate: np.ndarray  #: float64 (2,): [v.x of the current state, the last TD error]
    rng: np.ndarray  #: uint64 (4,): xoshiro256** state
    idx: np.ndarray  #: the trace's rows (SparseTrace.idx)
    val: np.ndarray  #: their values (SparseTrace.val)
    scale: np.ndarray  #: the columns' scales (SparseTrace.scale)
    n_arr: np.ndarray  #: int64 (1,): the number of rows (SparseTrace.n)
    pos: np.ndarray  #: each feature's row + 1 (SparseTrace.pos)
    decays: np.ndarray  #: float64 (K,): each column's trace decay
    alphas: np.ndarray  #: float64 (K,): each column's step size
    scales: np.ndarray  #: float64 (K,): scratch
    ad: np.ndarray  #: float64 (K,): scratch
    cols: np.ndarray  #: int64 (K,): 0 .. K-1


class ACScalars(NamedTuple):
    """An actor-critic's constants."""

    kinds: tuple  #: K trace kinds (traces.ACCUMULATING or REPLACING), a compile-time constant
    gamma: float  #: discount
    log_sigma_c: float  #: log of the initial sigma
    sigma_min: float  #: lower bound on sigma
    hold_steps: int  #: steps each drawn action is held
    mean_mode: int  #: MEAN_PAPER or MEAN_SCORE
    sigma_mode: int  #: SIGMA_2011 or SIGMA_2013
    threshold: float  #: trace pruning threshold


@intrinsic
def _unowned(typingctx, arr):
    """A view of ``arr`` without a reference to its memory (a null meminfo), so that using it costs no
    reference counting: the caller keeps ``arr`` alive as long as the view is used."""
    if not isinstance(arr, types.Array):
        return None

    def codegen(context, builder, sig, args):
        out = context.make_array(sig.return_type)(context, builder, value=args[0])
        out.meminfo = cgutils.get_null_value(out.meminfo.type)
        out.parent = cgutils.get_null_value(out.parent.type)
        return out._getvalue()

    return arr(arr), codegen


@intrinsic
def _unowned_views(typingctx, tup):
    """``tup`` (a tuple or named tuple) with each array in it replaced by an unowned view (see :func:`_unowned`):
    the caller keeps the arrays alive as long as the views are used."""
    if not isinstance(tup, types.BaseTuple):
        return None

    def codegen(context, builder, sig, args):
        out = args[0]
        for i, typ in enumerate(sig.args[0]):
            item = builder.extract_value(out, i)
            if isinstance(typ, types.Array):
                view = context.make_array(typ)(context, builder, value=item)
                view.meminfo = cgutils.get_null_value(view.meminfo.type)
                view.parent = cgutils.get_null_value(view.parent.type)
                out = builder.insert_value(out, view._getvalue(), i)
            else:
                context.nrt.incref(builder, typ, item)  # the result is a new reference (a no-op for numbers)
        return out

    return tup(tup), codegen


@structref.register
class ACArgsType(types.StructRef):
    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class ACArgs(structref.StructRefProxy):
    """Opaque holder of an ActorCritic's kernel arguments: ``tiles`` (:class:`ACTiles`), ``arrays``
    (:class:`ACArrays`), ``scalars`` (:class:`ACScalars`), their arrays as unowned views, and in ``owner`` the
    arrays themselves, kept alive as long as it is."""


structref.define_proxy(ACArgs, ACArgsType, ["tiles", "arrays", "scalars", "owner"])


@njit(cache=True)
def make_ac_args(tiles, arrays, scalars):
    """Build an :class:`ACArgs` in compiled, cached code (constructing the proxy
    from Python would compile its constructor in every process: ~20 MB and a
    second of LLVM work)."""
    return ACArgs(_unowned_views(tiles), _unowned_views(arrays), scalars, (tiles, arrays))


@njit(cache=True, inline="always")
def ac_parts(p):
    """An :class:`ACArgs`'s fields as the three named tuples :func:`ac_step_core` takes: ``(tc, la, sc)``
    (:class:`ACTiles`, :class:`ACArrays`, :class:`ACScalars`).

    The arrays are made unowned views once more, here, so that their reference counts are known to be
    null where they are used: a loop that takes the parts once (:func:`ac_run`) then makes no reference
    counting calls per step (each read of a field of ``p`` is a call to NRT_incref and one to NRT_decref
    per array in it, which also keep LLVM from holding values in registers across them). The caller keeps
    ``p`` alive.
    """
    return _unowned_views(p.tiles), _unowned_views(p.arrays), p.scalars


@njit(cache=True, inline="always")
def ac_step_core(obs, reward, learn, greedy, tc, la, sc):
    """One full actor-critic step: features of ``obs``, learning, next action.

    ``tc``, ``la``, ``sc`` are an :class:`ACArgs`'s fields as :func:`ac_parts` gives them (the tile coder's,
    the learner's arrays, its constants). Column 0 of ``W`` is the critic ``v``;
    columns ``1 + 2i`` and ``2 + 2i`` are ``w_mu`` and ``w_sigma`` of action
    i. ``istate = [hold_left, started, steps]``; ``fstate = [v.x, delta]``
    caches the critic's value of the current state, computed after the last
    update, and the TD error of the last update (0 when the step learned nothing). On
    the first call after a start (``istate[1] == 0``) there is no transition
    to learn from: the observation is coded and an action selected.
    Otherwise, with x = x(s_t), a = a_t and mu, sigma computed at s_t, and
    xn = x(s_{t+1})::

        delta    = r + gamma v.xn - v.x
        e_v      = decays[0] e_v + x            (replacing: min(1, ...))
        e_mu_i   = decays[1+2i] e_mu_i + g_mu_i x
        e_sig_i  = decays[2+2i] e_sig_i + g_sig_i x
        W[:, k] += alphas[k] delta e_k

    then ``x <- xn`` and an action is drawn from N(mu(xn), sigma(xn)^2)
    (unless the previous one is still held), clipped into [a_low, a_high]
    into ``a_out``; ``a_raw`` keeps the unclipped draw, which is what the
    gradients use. Returns a status code. Invalid inputs and a non-finite TD
    error or gradient are caught before anything is written; if the update
    itself overflows, the non-finite value or mean at the new state is
    reported (DIVERGED) instead of acting on it.
    """
    W, x, xn, mu, sigma, a_raw, istate, fstate = la.W, la.x, la.xn, la.mu, la.sigma, la.a_raw, la.istate, la.fstate
    idx, n_arr, scales, ad = la.idx, la.n_arr, la.scales, la.ad
    if obs.shape[0] != tc.lo.shape[0]:
        return BAD_SHAPE
    if learn and istate[1] != 0 and n_arr[0] + xn.shape[0] > idx.shape[0]:
        return NEED_GROW  # before anything is written, so the retry repeats nothing
    s = tile_code(obs, tc.lo, tc.inv_span, tc.n_values, tc.t_inputs, tc.t_ndim, tc.t_res, tc.t_shift, tc.t_stride,
                  tc.t_base, tc.memory, tc.bias_index, tc.seed, tc.u, tc.clip_counts, tc.axes, xn)
    if s != 0:
        return s
    for s_ in range(xn.shape[0]):  # the trace rows of xn are looked up next step: fetch them meanwhile
        tr.prefetch_row(la.pos, xn[s_])
    m = xn.shape[0]
    A = mu.shape[0]
    delta = 0.0
    if istate[1] != 0:
        if not np.isfinite(reward):
            return BAD_REWARD
        if learn:
            delta = reward + sc.gamma * _dot_col(W, xn, 0) - fstate[0]
            if not np.isfinite(delta):
                return DIVERGED
            scales[0] = 1.0
            for i in range(A):
                dv = a_raw[i] - mu[i]
                s2 = sigma[i] * sigma[i]
                g_mu = dv if sc.mean_mode == MEAN_PAPER else dv / s2
                g_sg = dv * dv / s2 - 1.0 if sc.sigma_mode == SIGMA_2011 else dv * dv - s2
                if not (np.isfinite(g_mu) and np.isfinite(g_sg)):
                    return DIVERGED
                scales[1 + 2 * i] = g_mu
                scales[2 + 2 * i] = g_sg
            for k in range(W.shape[1]):
                ad[k] = la.alphas[k] * delta
            tr.step_apply_into(idx, la.val, la.scale, n_arr, la.pos, x, la.decays, scales, sc.kinds, W,
                               la.cols, ad, sc.threshold, scales, ad)
    for s_ in range(m):
        x[s_] = xn[s_]
    # policy (and critic value) at the new state, in one pass over its features, the sums in registers
    init = scales  # scratch: the sums' starting values [0, 0, log sigma_c, 0, log sigma_c, ...]
    init[0] = 0.0
    for i in range(A):
        init[1 + 2 * i] = 0.0
        init[2 + 2 * i] = sc.log_sigma_c
    acc = tr.load_tuple(init, sc.kinds)  # the sums in registers (one per column of W)
    for s_ in range(m):
        acc = tr.add_row(acc, W, x[s_])
    v = acc[0]
    for i in range(A):
        mu[i] = acc[1 + 2 * i]
        sigma[i] = acc[2 + 2 * i]
    fstate[0] = v
    fstate[1] = delta
    if not np.isfinite(v):
        return DIVERGED
    for i in range(A):
        if not np.isfinite(mu[i]):
            return DIVERGED
        ls = sigma[i]
        if ls > 700.0:
            ls = 700.0
        sg = np.exp(ls)
        if sg < sc.sigma_min:
            sg = sc.sigma_min
        sigma[i] = sg
    if istate[0] <= 0:  # time for a new action (held for hold_steps steps)
        for i in range(A):
            a_raw[i] = mu[i] if greedy else mu[i] + sigma[i] * normal(la.rng)
        istate[0] = sc.hold_steps
    istate[0] -= 1
    for i in range(A):
        a = a_raw[i]
        if a < la.a_low[i]:
            a = la.a_low[i]
        elif a > la.a_high[i]:
            a = la.a_high[i]
        la.a_out[i] = a
    istate[1] = 1
    istate[2] += 1
    return OK


@njit(cache=True, inline="always")
def ac_step(obs, reward, learn, greedy, p):
    """:func:`ac_step_core` with the parts of the :class:`ACArgs` ``p``: one full actor-critic step."""
    tc, la, sc = ac_parts(p)
    return ac_step_core(obs, reward, learn, greedy, tc, la, sc)


@njit(cache=True)
def ac_step_packed(obs, reward, learn, greedy, p):
    """:func:`ac_step`, compiled as its own entry point for calls from Python."""
    return ac_step(obs, reward, learn, greedy, p)


@njit(cache=True)
def ac_run(O, R, learn, greedy, A_out, p):
    """:func:`ac_step` over every row: ``R[t]`` is the reward on arriving at ``O[t]``.

    Writes the clipped actions into ``A_out[t]``. Returns ``(t, status)``:
    t = -1 on success, else the first row that failed (rows before it done).
    """
    O = _unowned(O)  # the row views O[t] then cost no reference counting
    tc, la, sc = ac_parts(p)  # once: the loop then reads no field of p (see ac_parts)
    a_out = la.a_out
    for t in range(O.shape[0]):
        s = ac_step_core(O[t], R[t], learn, greedy, tc, la, sc)
        if s != OK:
            return t, s
        for i in range(a_out.shape[0]):
            A_out[t, i] = a_out[i]
    return -1, OK
