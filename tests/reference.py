"""Dense, textbook reference implementations for checking the sparse kernels.

Written directly from the update equations with full-length numpy vectors,
sharing no code with ``myolearn.learn`` (only the random normal draws, which
are checked separately against an independent xoshiro256** in test_rng).
"""

from __future__ import annotations

import numpy as np


def dense(x_idx, n):
    """The count vector of a list of active indices."""
    x = np.zeros(n)
    np.add.at(x, np.asarray(x_idx, dtype=np.int64), 1.0)
    return x


def td_lambda(n, X, C, G, *, alpha, lam, gamma0, replacing, decay_uses_gamma=True, threshold=0.0):
    """Dense TD(lambda) over transitions X[t] -> X[t+1] with cumulants C[t] and discounts G[t] at X[t+1].

    ``threshold``: trace entries below it are zeroed after each update (the
    sparse traces' documented truncation). Returns the weight vector after
    every update, shape (T-1, n).
    """
    w = np.zeros(n)
    e = np.zeros(n)
    g_prev = gamma0
    out = []
    for t in range(len(X) - 1):
        x, xn = dense(X[t], n), dense(X[t + 1], n)
        delta = C[t] + G[t] * w @ xn - w @ x
        d = lam * (g_prev if decay_uses_gamma else 1.0)
        e = d * e + x
        if replacing:
            e = np.minimum(e, 1.0)
        w = w + alpha * delta * e
        e[np.abs(e) < threshold] = 0.0
        g_prev = G[t]
        out.append(w.copy())
    return np.array(out)


def true_online_td(n, X, C, G, *, alpha, lam, gamma0, threshold=0.0):
    """Dense true online TD(lambda) (Sutton and Barto 2018, p. 300)."""
    w = np.zeros(n)
    z = np.zeros(n)
    v_old = 0.0
    g_prev = gamma0
    out = []
    for t in range(len(X) - 1):
        x, xn = dense(X[t], n), dense(X[t + 1], n)
        v, vn = w @ x, w @ xn
        delta = C[t] + G[t] * vn - v
        gl = g_prev * lam
        zx = z @ x
        z = gl * z
        z[np.abs(z) < threshold] = 0.0  # truncation after the decay, as the sparse dutch trace
        z = z + (1 - alpha * gl * zx) * x
        w = w + alpha * (delta + v - v_old) * z - alpha * (v - v_old) * x
        v_old = vn
        g_prev = G[t]
        out.append(w.copy())
    return np.array(out)


def actor_critic(
    n,
    X,
    R,
    normals,
    *,
    A,
    alpha_v,
    alpha_mu,
    alpha_sigma,
    gamma,
    lambda_v,
    lambda_w,
    replacing_critic,
    mean_score,
    sigma_2013,
    sigma_c,
    sigma_min,
    low,
    high,
    hold,
    decay_uses_gamma=True,
    threshold=0.0,
    deltas=None,
):
    """Dense continuous actor-critic: returns (W history (T, n, 1+2A), clipped actions (T, A)).

    ``deltas``: a list that receives each step's TD error (0 at the first step).

    ``X[t]`` are the active features at step t, ``R[t]`` the reward on
    arriving there (R[0] unused), ``normals`` the standard normal draws in the
    order they are consumed (one per actor per new action).
    """
    v = np.zeros(n)
    wm = np.zeros((A, n))
    ws = np.zeros((A, n))
    ev = np.zeros(n)
    em = np.zeros((A, n))
    es = np.zeros((A, n))
    g = gamma if decay_uses_gamma else 1.0
    k = 0
    hold_left = 0
    a = np.zeros(A)
    hist, acts = [], []
    for t in range(len(X)):
        x = dense(X[t], n)
        if t == 0 and deltas is not None:
            deltas.append(0.0)
        if t > 0:
            xp = dense(X[t - 1], n)
            mu = wm @ xp
            sigma = np.maximum(np.exp(np.minimum(ws @ xp + np.log(sigma_c), 700.0)), sigma_min)
            delta = R[t] + gamma * v @ x - v @ xp
            if deltas is not None:
                deltas.append(delta)
            ev = g * lambda_v * ev + xp
            if replacing_critic:
                ev = np.minimum(ev, 1.0)
            v = v + alpha_v * delta * ev
            d = a - mu
            g_mu = d / sigma**2 if mean_score else d
            g_sg = d**2 - sigma**2 if sigma_2013 else d**2 / sigma**2 - 1
            em = g * lambda_w * em + g_mu[:, None] * xp[None, :]
            es = g * lambda_w * es + g_sg[:, None] * xp[None, :]
            wm = wm + alpha_mu * delta * em
            ws = ws + alpha_sigma * delta * es
            dead = np.maximum(np.abs(ev), np.maximum(np.abs(em).max(axis=0), np.abs(es).max(axis=0))) < threshold
            ev[dead] = 0.0
            em[:, dead] = 0.0
            es[:, dead] = 0.0
        mu = wm @ x
        sigma = np.maximum(np.exp(np.minimum(ws @ x + np.log(sigma_c), 700.0)), sigma_min)
        if hold_left <= 0:
            a = mu + sigma * normals[k : k + A]
            k += A
            hold_left = hold
        hold_left -= 1
        W = np.empty((n, 1 + 2 * A))
        W[:, 0] = v
        W[:, 1::2] = wm.T
        W[:, 2::2] = ws.T
        hist.append(W)
        acts.append(np.clip(a, low, high))
    return np.array(hist), np.array(acts)


def tiles_unhashed(u, resolution, n_tilings, base, offsets="asymmetric"):
    """Reference grid tile indices of a point u in [0,1]^d (one group, no integer inputs)."""
    d = len(u)
    out = []
    for t in range(n_tilings):
        flat = 0
        stride = 1
        for a in range(d):
            shift = (t / n_tilings) if offsets == "uniform" else ((t * (2 * a + 1)) % n_tilings) / n_tilings
            c = min(int(np.floor(u[a] * resolution + shift)), resolution - 1)
            flat += c * stride
            stride *= resolution
        out.append(base + t * resolution**d + flat)
    return out
