"""Classic time-domain EMG features over windows (Hudgins et al. 1993 and followers).

Definitions (``x`` is one window of one channel, N samples):

=====  ==============================================================
MAV    mean absolute value, ``mean(|x|)``
IAV    integrated absolute value, ``sum(|x|)``
RMS    root mean square, ``sqrt(mean(x^2))``
VAR    ``mean(x^2)`` (the zero-mean variance of EMG, as LibEMG's MATLAB
       reference computes it)
WL     waveform length, ``sum(|x[i+1] - x[i]|)``
ZC     zero crossings: ``x[i] x[i+1] < 0`` (threshold 0; exact zeros do not
       count as crossings)
SSC    slope sign changes: ``d[i] d[i+1] <= 0`` with ``d = diff(x)``
       (threshold 0; a flat step counts as a change)
=====  ==============================================================

With these thresholds the features equal the MATLAB values that LibEMG
ships as its reference (``libemg_reference/matlab_*.csv``, windows of 200
samples every 25; tests check it).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["windows", "FEATURES", "extract"]


def windows(x: np.ndarray, window: int, increment: int) -> np.ndarray:
    """Windows of ``x`` (n_samples, n_channels) as a view (n_windows, window, n_channels)."""
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 2:
        raise ValueError(f"x must be (n_samples, n_channels), got shape {x.shape}")
    if window < 1 or increment < 1:
        raise ValueError(f"window and increment must be >= 1, got {window} and {increment}")
    if x.shape[0] < window:
        return np.empty((0, window, x.shape[1]))
    v = np.lib.stride_tricks.sliding_window_view(x, window, axis=0)  # (n - w + 1, C, w)
    return v[::increment].transpose(0, 2, 1)


def _mav(w):
    return np.abs(w).mean(axis=1)


def _iav(w):
    return np.abs(w).sum(axis=1)


def _rms(w):
    return np.sqrt((w * w).mean(axis=1))


def _var(w):
    return (w * w).mean(axis=1)


def _wl(w):
    return np.abs(np.diff(w, axis=1)).sum(axis=1)


def _zc(w):
    return (w[:, :-1] * w[:, 1:] < 0).sum(axis=1).astype(np.float64)


def _ssc(w):
    d = np.diff(w, axis=1)
    return (d[:, :-1] * d[:, 1:] <= 0).sum(axis=1).astype(np.float64)


FEATURES: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "MAV": _mav,
    "IAV": _iav,
    "RMS": _rms,
    "VAR": _var,
    "WL": _wl,
    "ZC": _zc,
    "SSC": _ssc,
}


def extract(x: np.ndarray, names: Sequence[str], window: int, increment: int) -> dict[str, np.ndarray]:
    """Features ``names`` of ``x`` (n_samples, n_channels): each (n_windows, n_channels)."""
    unknown = [n for n in names if n not in FEATURES]
    if unknown:
        raise ValueError(f"unknown feature(s) {unknown}; known: {sorted(FEATURES)}")
    x = np.asarray(x, dtype=np.float64)
    if not np.isfinite(x).all():
        i, j = np.argwhere(~np.isfinite(x))[0]
        raise ValueError(f"sample {i} of channel {j} is not finite")
    w = windows(x, window, increment)
    return {n: FEATURES[n](w) for n in names}
