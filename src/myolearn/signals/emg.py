"""EMG conditioning: rectification and smoothing, windowed MAV, differential
channels, and calibration to [0, 1]."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["Smoother", "windowed_mav", "differential", "Calibration", "StreamingMAV"]


class Smoother:
    """The 2011 paper's rectify-and-average, ``s <- (1 - tau) s + tau |x|`` per channel.

    ``tau = 0.05`` in the paper (per sample of the learner's rate). Call with
    a block (n_samples, n_channels) or one sample; the state carries over, so
    chunked and whole processing agree.
    """

    def __init__(self, n_channels: int, tau: float = 0.05, s0: float = 0.0) -> None:
        if not 0 < tau <= 1:
            raise ValueError(f"tau must be in (0, 1], got {tau}")
        self.tau = float(tau)
        self.s = np.full(int(n_channels), float(s0))

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        one = x.ndim == 1
        X = np.abs(x[None, :] if one else x)
        if X.shape[1] != self.s.shape[0]:
            raise ValueError(f"expected {self.s.shape[0]} channels, got shape {x.shape}")
        if not np.isfinite(X).all():
            i, j = np.argwhere(~np.isfinite(X))[0]
            raise ValueError(f"sample {i} of channel {j} is not finite; smoother state unchanged")
        # y_t = (1 - tau) y_{t-1} + tau |x_t|, as an IIR filter with the carried state
        from scipy.signal import lfilter

        y, zf = lfilter([self.tau], [1.0, -(1.0 - self.tau)], X, axis=0, zi=((1 - self.tau) * self.s)[None, :])
        self.s = y[-1].copy()
        return y[0] if one else y


def windowed_mav(x: np.ndarray, window: int, increment: int) -> np.ndarray:
    """Mean absolute value over windows of ``window`` samples every ``increment`` samples.

    ``x``: (n_samples, n_channels). Returns (n_windows, n_channels); the
    window ending at sample ``k * increment + window - 1`` is row k.
    """
    from .features import windows as _windows

    return np.abs(_windows(x, window, increment)).mean(axis=1)


class StreamingMAV:
    """A causal moving mean-absolute-value over the last ``window`` samples (live use)."""

    def __init__(self, n_channels: int, window: int) -> None:
        if window < 1:
            raise ValueError(f"window must be >= 1, got {window}")
        self.buf = np.zeros((int(window), int(n_channels)))
        self.i = 0
        self.filled = 0
        self.total = np.zeros(int(n_channels))

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Push one sample (n_channels,) and return the MAV of the last ``window`` samples."""
        a = np.abs(np.asarray(x, dtype=np.float64))
        if not np.isfinite(a).all():
            raise ValueError("non-finite EMG sample; MAV state unchanged")
        self.total += a - self.buf[self.i]
        self.buf[self.i] = a
        self.i = (self.i + 1) % self.buf.shape[0]
        self.filled = min(self.filled + 1, self.buf.shape[0])
        return self.total / self.filled


def differential(s: np.ndarray, pairs: Sequence[tuple[int, int]]) -> np.ndarray:
    """Differences of opposing channels, e.g. ``s1 = BI - TRI``, ``s2 = WF - WE`` (2011).

    ``s``: (..., n_channels); ``pairs``: (agonist, antagonist) channel numbers.
    Returns (..., len(pairs)).
    """
    s = np.asarray(s, dtype=np.float64)
    return np.stack([s[..., a] - s[..., b] for a, b in pairs], axis=-1)


class Calibration:
    """Per-channel range recorded during a calibration period, then mapping to [0, 1].

    ``observe()`` the calibration data (any number of blocks), then call the
    object to normalise; values outside the recorded range are clipped and
    counted in ``clip_counts``. ``low_percentile``/``high_percentile`` make the
    range robust to outliers (0 and 100: the exact min and max).
    """

    def __init__(self, n_channels: int, low_percentile: float = 0.0, high_percentile: float = 100.0) -> None:
        self.n = int(n_channels)
        self.pl, self.ph = float(low_percentile), float(high_percentile)
        self._seen: list[np.ndarray] = []
        self.low: np.ndarray | None = None
        self.high: np.ndarray | None = None
        self.clip_counts = np.zeros(self.n, dtype=np.int64)

    def observe(self, x: np.ndarray) -> None:
        x = np.atleast_2d(np.asarray(x, dtype=np.float64))
        if x.shape[1] != self.n:
            raise ValueError(f"expected {self.n} channels, got shape {x.shape}")
        self._seen.append(x[np.isfinite(x).all(axis=1)])
        allx = np.concatenate(self._seen)
        self.low = np.percentile(allx, self.pl, axis=0)
        self.high = np.percentile(allx, self.ph, axis=0)

    @property
    def ranges(self) -> list[tuple[float, float]]:
        """(low, high) per channel, for a TileCoder (a zero-width range is widened by 1e-9)."""
        if self.low is None:
            raise RuntimeError("Calibration has observed no data")
        hi = np.where(self.high > self.low, self.high, self.low + 1e-9)
        return list(zip(self.low.tolist(), hi.tolist(), strict=True))

    def __call__(self, x: np.ndarray) -> np.ndarray:
        lo, hi = np.array(self.ranges).T
        u = (np.asarray(x, dtype=np.float64) - lo) / (hi - lo)
        out = (u < 0) | (u > 1)
        self.clip_counts += np.atleast_2d(out).sum(axis=0)
        return np.clip(u, 0.0, 1.0)
