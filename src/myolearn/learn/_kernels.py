"""Compiled learning kernels behind the plain Python learner classes.

Conventions shared by every kernel here:

* features are lists of active indices (int64), repeats counting as values
  of 2, 3, ... (hash collisions);
* weights are one row-major matrix ``W[n_features, K]`` per learner, so the
  columns of one feature share a cache line;
* a kernel validates its inputs and checks that its results are finite
  before it writes anything, and reports problems through a status code
  (0 success) that the Python wrapper turns into an exception naming them.
  Weights are never left half-updated.
"""

from __future__ import annotations

import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.experimental import structref
from numba.extending import intrinsic

from ..features._kernels import tile_code
from . import traces as tr
from .rng import normal

OK = 0
NEED_GROW = 1
BAD_CUMULANT = 2
BAD_GAMMA = 3
DIVERGED = 4
BAD_REWARD = 5
BAD_INDEX = 6
BAD_SHAPE = 7


@njit(cache=True, inline="always")
def _indices_ok(x, n):
    for s in range(x.shape[0]):
        if x[s] < 0 or x[s] >= n:
            return False
    return True


@njit(cache=True, inline="always")
def _dot_col(W, x, k):
    """``W[x, k].sum()`` for valid indices ``x`` (the callers check them: as unsigned indices they are not tested
    for wraparound)."""
    acc = 0.0
    for s in range(x.shape[0]):
        acc += W[np.uint64(x[s]), k]
    return acc


@njit(cache=True, inline="always")
def predict(W, x, out):
    """``out[k] = W[:, k] . x`` for every column k."""
    K = W.shape[1]
    for k in range(K):
        out[k] = 0.0
    for s in range(x.shape[0]):
        f = x[s]
        for k in range(K):
            out[k] += W[f, k]


# --------------------------------------------------------------------------- TD(lambda) / Horde
@njit(cache=True, inline="always")
def horde_update(
    W, x, xn, cumulant, gamma_next, gamma_prev, lam, alpha, group, group_first,
    kinds, decay_uses_gamma, idx, val, scale, n_arr, pos, threshold,
    v_buf, delta, decays, ones,
):
    """One TD(lambda) step for G GVFs (columns of W) sharing the features x -> xn.

    GVF ``i`` belongs to trace group ``group[i]`` (same gamma and lambda);
    group ``g``'s trace decays by ``lam[g] * gamma_prev[group_first[g]]``
    (or ``lam[g]`` alone when ``decay_uses_gamma`` is false, the 2011/2013
    papers' literal pseudocode). ``gamma_prev`` (the discount at S_t) is
    replaced by ``gamma_next`` (at S_{t+1}) at the end of the step.

    ``delta = c + gamma_next * W.xn - W.x``; ``e_g <- decay_g e_g + x``;
    ``W[:, i] += alpha[i] * delta[i] * e_{group[i]}``.
    """
    G = W.shape[1]
    Kt = val.shape[1]
    m = x.shape[0]
    if not (_indices_ok(x, W.shape[0]) and _indices_ok(xn, W.shape[0])):
        return BAD_INDEX
    if n_arr[0] + m > idx.shape[0]:
        return NEED_GROW
    for i in range(G):
        if not np.isfinite(cumulant[i]):
            return BAD_CUMULANT
        g = gamma_next[i]
        if not (g >= 0.0 and g <= 1.0):
            return BAD_GAMMA
    predict(W, x, v_buf)
    for i in range(G):
        delta[i] = cumulant[i] - v_buf[i]
    predict(W, xn, v_buf)
    for i in range(G):
        d = delta[i] + gamma_next[i] * v_buf[i]
        if not np.isfinite(d):
            return DIVERGED
        delta[i] = d
    for g in range(Kt):
        decays[g] = lam[g] * gamma_prev[group_first[g]] if decay_uses_gamma else lam[g]
    for i in range(G):
        v_buf[i] = alpha[i] * delta[i]  # reuse as alpha * delta
    tr.step_apply(idx, val, scale, n_arr, pos, x, decays, ones, kinds, W, group, v_buf, threshold)
    for i in range(G):
        gamma_prev[i] = gamma_next[i]
    return OK


@njit(cache=True)
def horde_learn_batch(
    W, X, C, gamma_next, gamma_prev, lam, alpha, group, group_first,
    kinds, decay_uses_gamma, idx, val, scale, n_arr, pos, threshold,
    v_buf, delta, decays, ones, P,
):
    """Learn from the transitions X[t] -> X[t+1] with cumulants C[t] (t < T-1).

    ``P[t]`` receives the predictions at X[t] made before the update of step
    t (``P[T-1]`` after the last update). Returns ``(t, status)``; t = -1 on
    success, else the step that failed (nothing of that step was written).
    """
    T = X.shape[0]
    for t in range(T - 1):
        predict(W, X[t], P[t])
        s = horde_update(
            W, X[t], X[t + 1], C[t], gamma_next, gamma_prev, lam, alpha, group, group_first,
            kinds, decay_uses_gamma, idx, val, scale, n_arr, pos, threshold, v_buf, delta, decays, ones,
        )
        if s != OK:
            return t, s
    if T > 0:
        predict(W, X[T - 1], P[T - 1])
    return -1, OK


# --------------------------------------------------------------------------- true online TD(lambda)
@njit(cache=True)
def true_online_update(W, x, xn, cumulant, gamma_next, gamma_prev, lam, alpha,
                       idx, val, n_arr, pos, threshold, fstate):
    """True online TD(lambda) (van Seijen and Sutton 2014; Sutton and Barto 2018, p. 300).

    ``fstate = [v_old, delta]``. With v = w.x, v' = w.xn::

        delta = c + gamma' v' - v
        z     = gamma lambda z + (1 - alpha gamma lambda z.x) x      (dutch trace)
        w     = w + alpha (delta + v - v_old) z - alpha (v - v_old) x
        v_old = v'
    """
    m = x.shape[0]
    if not (_indices_ok(x, W.shape[0]) and _indices_ok(xn, W.shape[0])):
        return BAD_INDEX
    if n_arr[0] + m > idx.shape[0]:
        return NEED_GROW
    if not np.isfinite(cumulant):
        return BAD_CUMULANT
    if not (gamma_next >= 0.0 and gamma_next <= 1.0):
        return BAD_GAMMA
    v = _dot_col(W, x, 0)
    vn = _dot_col(W, xn, 0)
    d = cumulant + gamma_next * vn - v
    if not np.isfinite(d):
        return DIVERGED
    gl = gamma_prev[0] * lam
    tr.dutch_add(idx, val, n_arr, pos, x, alpha, gl, threshold)
    a1 = alpha * (d + v - fstate[0])
    a2 = alpha * (v - fstate[0])
    for j in range(n_arr[0]):
        W[idx[j], 0] += a1 * val[j, 0]
    for s in range(m):
        W[x[s], 0] -= a2
    fstate[0] = vn
    fstate[1] = d
    gamma_prev[0] = gamma_next
    return OK


# --------------------------------------------------------------------------- continuous actor-critic
MEAN_PAPER = 0  # (a - mu) x, as the 2011 and 2013 papers write it
MEAN_SCORE = 1  # (a - mu) / sigma^2 x, the score of the Gaussian
SIGMA_2011 = 0  # [(a - mu)^2 / sigma^2 - 1] x
SIGMA_2013 = 1  # [(a - mu)^2 - sigma^2] x


# --------------------------------------------------------------------------- packed arguments
# Unboxing ~45 arguments costs ~2.5 us per call from Python, and CPython
# compiles calls with more than 30 arguments as *args calls, which numba can
# neither inline nor make cheap. So an ActorCritic's arrays and constants
# live in one StructRef (``ACArgs``, built by ActorCritic._bind), and the
# kernels take it as one argument. Its array fields are unowned views (no
# reference to their memory, see _unowned) and the field ``owner`` holds the
# arrays themselves: every read of a field in a step would otherwise cost an
# atomic increment and decrement of a reference count (ac_run spent ~14% of
# its time in NRT_incref/NRT_decref, measured with perf). Even so, each read
# of a field is two calls (numba's NRT_incref and NRT_decref are never
# inlined, and a null reference is checked inside them): ac_run therefore
# reads the fields once, before its loop (ac_parts), and its steps take them
# as tuples whose references are known to be null, which costs no call
# (measured in docs/benchmarks.md). A field read out of
# compiled code into Python would be a dangling view, so ACArgs has no Python
# attribute accessors, and none may be added for its array fields.
AC_ARG_NAMES = (
    # tile coder (TileCoder.kernel_args, in order)
    "lo", "inv_span", "n_values", "t_inputs", "t_ndim", "t_res", "t_shift", "t_stride", "t_base",
    "memory", "bias_index", "seed", "u", "clip_counts", "axes",
    # learner
    "W", "x", "xn", "mu", "sigma", "a_raw", "a_out", "a_low", "a_high", "istate", "fstate", "rng",
    "idx", "val", "scale", "n_arr", "pos", "decays", "alphas", "kinds", "scales", "ad", "cols",
    "gamma", "log_sigma_c", "sigma_min", "hold_steps", "mean_mode", "sigma_mode", "threshold",
)
#: the fields of an ACArgs: the arguments above (their arrays as unowned views) and ``owner``, the arrays
AC_FIELDS = (*AC_ARG_NAMES, "owner")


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


@structref.register
class ACArgsType(types.StructRef):
    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class ACArgs(structref.StructRefProxy):
    """Opaque holder of an ActorCritic's kernel arguments (see AC_ARG_NAMES): unowned views of its arrays and,
    in ``owner``, the arrays, kept alive as long as it is."""


structref.define_proxy(ACArgs, ACArgsType, list(AC_FIELDS))


@njit(cache=True)
def make_ac_args(
    lo, inv_span, n_values, t_inputs, t_ndim, t_res, t_shift, t_stride, t_base, memory,
    bias_index, seed, u, clip_counts, axes, W, x, xn, mu, sigma, a_raw, a_out, a_low, a_high, istate,
    fstate, rng, idx, val, scale, n_arr, pos, decays, alphas, kinds, scales, ad, cols, gamma,
    log_sigma_c, sigma_min, hold_steps, mean_mode, sigma_mode, threshold,
):
    """Build an :class:`ACArgs` in compiled, cached code (constructing the proxy
    from Python would compile its constructor in every process: ~20 MB and a
    second of LLVM work)."""
    u_ = _unowned
    return ACArgs(
        u_(lo), u_(inv_span), u_(n_values), u_(t_inputs), u_(t_ndim), u_(t_res), u_(t_shift), u_(t_stride),
        u_(t_base), memory, bias_index, seed, u_(u), u_(clip_counts), axes, u_(W), u_(x), u_(xn), u_(mu), u_(sigma),
        u_(a_raw), u_(a_out), u_(a_low), u_(a_high), u_(istate), u_(fstate), u_(rng), u_(idx), u_(val),
        u_(scale), u_(n_arr), u_(pos), u_(decays), u_(alphas), kinds, u_(scales), u_(ad), u_(cols), gamma,
        log_sigma_c, sigma_min, hold_steps, mean_mode, sigma_mode, threshold,
        (lo, inv_span, n_values, t_inputs, t_ndim, t_res, t_shift, t_stride, t_base, u, clip_counts, W, x, xn,
         mu, sigma, a_raw, a_out, a_low, a_high, istate, fstate, rng, idx, val, scale, n_arr, pos, decays,
         alphas, scales, ad, cols),
    )


#: ``la[AC_A_OUT]`` is the action array ``a_out`` (in the learner's tuple of :func:`ac_parts`)
AC_A_OUT = 6


@njit(cache=True, inline="always")
def ac_parts(p):
    """An :class:`ACArgs`'s fields as the three tuples :func:`ac_step_core` takes: ``(tc, la, sc)``.

    The arrays are made unowned views once more, here, so that their reference counts are known to be
    null where they are used: a loop that takes the parts once (:func:`ac_run`) then makes no reference
    counting calls per step (each read of a field of ``p`` is a call to NRT_incref and one to NRT_decref,
    which also keep LLVM from holding values in registers across them). The caller keeps ``p`` alive.
    """
    u_ = _unowned
    tc = (u_(p.lo), u_(p.inv_span), u_(p.n_values), u_(p.t_inputs), u_(p.t_ndim), u_(p.t_res), u_(p.t_shift),
          u_(p.t_stride), u_(p.t_base), p.memory, p.bias_index, p.seed, u_(p.u), u_(p.clip_counts), p.axes)
    la = (u_(p.W), u_(p.x), u_(p.xn), u_(p.mu), u_(p.sigma), u_(p.a_raw), u_(p.a_out), u_(p.a_low),
          u_(p.a_high), u_(p.istate), u_(p.fstate), u_(p.rng), u_(p.idx), u_(p.val), u_(p.scale), u_(p.n_arr),
          u_(p.pos), u_(p.decays), u_(p.alphas), u_(p.scales), u_(p.ad), u_(p.cols))
    sc = (p.kinds, p.gamma, p.log_sigma_c, p.sigma_min, p.hold_steps, p.mean_mode, p.sigma_mode, p.threshold)
    return tc, la, sc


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
    (lo, inv_span, n_values, t_inputs, t_ndim, t_res, t_shift, t_stride, t_base, memory, bias_index, seed,
     u, clip_counts, axes) = tc
    (W, x, xn, mu, sigma, a_raw, a_out, a_low, a_high, istate, fstate, rng, idx, val, scale, n_arr, pos,
     decays, alphas, scales, ad, cols) = la
    (kinds, gamma, log_sigma_c, sigma_min, hold_steps, mean_mode, sigma_mode, threshold) = sc
    if obs.shape[0] != lo.shape[0]:
        return BAD_SHAPE
    if learn and istate[1] != 0 and n_arr[0] + xn.shape[0] > idx.shape[0]:
        return NEED_GROW  # before anything is written, so the retry repeats nothing
    s = tile_code(obs, lo, inv_span, n_values, t_inputs, t_ndim, t_res, t_shift,
                  t_stride, t_base, memory, bias_index, seed, u, clip_counts, axes, xn)
    if s != 0:
        return s
    for s_ in range(xn.shape[0]):  # the trace rows of xn are looked up next step: fetch them meanwhile
        tr.prefetch_row(pos, xn[s_])
    m = xn.shape[0]
    A = mu.shape[0]
    delta = 0.0
    if istate[1] != 0:
        if not np.isfinite(reward):
            return BAD_REWARD
        if learn:
            delta = reward + gamma * _dot_col(W, xn, 0) - fstate[0]
            if not np.isfinite(delta):
                return DIVERGED
            scales[0] = 1.0
            for i in range(A):
                dv = a_raw[i] - mu[i]
                s2 = sigma[i] * sigma[i]
                g_mu = dv if mean_mode == MEAN_PAPER else dv / s2
                g_sg = dv * dv / s2 - 1.0 if sigma_mode == SIGMA_2011 else dv * dv - s2
                if not (np.isfinite(g_mu) and np.isfinite(g_sg)):
                    return DIVERGED
                scales[1 + 2 * i] = g_mu
                scales[2 + 2 * i] = g_sg
            for k in range(W.shape[1]):
                ad[k] = alphas[k] * delta
            tr.step_apply_into(idx, val, scale, n_arr, pos, x, decays, scales, kinds, W,
                               cols, ad, threshold, scales, ad)
    for s_ in range(m):
        x[s_] = xn[s_]
    # policy (and critic value) at the new state, in one pass over its features, the sums in registers
    init = scales  # scratch: the sums' starting values [0, 0, log sigma_c, 0, log sigma_c, ...]
    init[0] = 0.0
    for i in range(A):
        init[1 + 2 * i] = 0.0
        init[2 + 2 * i] = log_sigma_c
    acc = tr.load_tuple(init, kinds)  # the sums in registers (one per column of W)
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
        if sg < sigma_min:
            sg = sigma_min
        sigma[i] = sg
    if istate[0] <= 0:  # time for a new action (held for hold_steps steps)
        for i in range(A):
            a_raw[i] = mu[i] if greedy else mu[i] + sigma[i] * normal(rng)
        istate[0] = hold_steps
    istate[0] -= 1
    for i in range(A):
        a = a_raw[i]
        if a < a_low[i]:
            a = a_low[i]
        elif a > a_high[i]:
            a = a_high[i]
        a_out[i] = a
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
    a_out = la[AC_A_OUT]
    for t in range(O.shape[0]):
        s = ac_step_core(O[t], R[t], learn, greedy, tc, la, sc)
        if s != OK:
            return t, s
        for i in range(a_out.shape[0]):
            A_out[t, i] = a_out[i]
    return -1, OK
