"""Causal streaming EMG filters with carried state.

The 2011 paper filters raw EMG with a 60 Hz notch (power line) and a 10 Hz
high-pass (motion artefact). These filters are IIR second-order sections run
with ``scipy.signal.sosfilt`` and its ``zi`` state, so a recording processed
in chunks of any size gives exactly what processing it whole gives, and the
same object runs live, sample block by sample block. (LibEMG filters with
``filtfilt``, which looks into the future and cannot run live.)
"""

from __future__ import annotations

import numpy as np
from scipy import signal

__all__ = ["StreamingFilter", "notch", "highpass", "lowpass", "bandpass", "emg_prefilter"]


class StreamingFilter:
    """A causal IIR filter (second-order sections) over ``n_channels`` with carried state.

    Parameters
    ----------
    sos : array (n_sections, 6)
        The filter, e.g. from ``scipy.signal.butter(..., output="sos")``.
    n_channels : int
    fs : float
        Sample rate in Hz (kept for reporting).

    Call it with blocks of shape (n_samples, n_channels) (or (n_channels,)
    for one sample); it returns the filtered block and keeps its state for
    the next one. Non-finite samples raise ``ValueError`` naming the sample
    and channel, and leave the state unchanged.
    """

    def __init__(self, sos: np.ndarray, n_channels: int, fs: float) -> None:
        self.sos = np.atleast_2d(np.asarray(sos, dtype=np.float64))
        if self.sos.shape[1] != 6:
            raise ValueError(f"sos must have 6 columns, got shape {self.sos.shape}")
        self.n_channels = int(n_channels)
        self.fs = float(fs)
        self.reset()

    def reset(self, x0: np.ndarray | None = None) -> None:
        """Zero the state, or set it to the steady state of a constant input ``x0`` (per channel)."""
        zi = signal.sosfilt_zi(self.sos)  # (n_sections, 2) for a unit step
        base = np.zeros(self.n_channels) if x0 is None else np.broadcast_to(np.asarray(x0, float), (self.n_channels,))
        self.zi = zi[:, :, None] * base[None, None, :]  # (n_sections, 2, n_channels)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        one = x.ndim == 1
        X = x[None, :] if one else x
        if X.ndim != 2 or X.shape[1] != self.n_channels:
            raise ValueError(f"expected samples of {self.n_channels} channels, got shape {x.shape}")
        bad = ~np.isfinite(X)
        if bad.any():
            i, j = np.argwhere(bad)[0]
            raise ValueError(f"sample {i} of channel {j} is not finite ({X[i, j]!r}); filter state unchanged")
        y, zf = signal.sosfilt(self.sos, X, axis=0, zi=self.zi)
        self.zi = zf
        return y[0] if one else y

    def response(self, freqs: np.ndarray) -> np.ndarray:
        """Magnitude response |H(f)| at the given frequencies (Hz)."""
        _, h = signal.sosfreqz(self.sos, worN=np.asarray(freqs, float), fs=self.fs)
        return np.abs(h)


def _check_fs(fs: float, f: float, what: str) -> None:
    if not (0 < f < fs / 2):
        raise ValueError(f"{what} {f} Hz must be between 0 and the Nyquist frequency {fs / 2} Hz")


def notch(fs: float, n_channels: int, f0: float = 60.0, q: float = 30.0) -> StreamingFilter:
    """A power-line notch at ``f0`` Hz (60 Hz as in the 2011 paper; 50 Hz in Europe)."""
    _check_fs(fs, f0, "notch frequency")
    b, a = signal.iirnotch(f0, q, fs=fs)
    return StreamingFilter(signal.tf2sos(b, a), n_channels, fs)


def highpass(fs: float, n_channels: int, fc: float = 10.0, order: int = 4) -> StreamingFilter:
    """A Butterworth high-pass at ``fc`` Hz (10 Hz in the 2011 paper: motion artefact)."""
    _check_fs(fs, fc, "cut-off")
    return StreamingFilter(signal.butter(order, fc, "highpass", fs=fs, output="sos"), n_channels, fs)


def lowpass(fs: float, n_channels: int, fc: float, order: int = 4) -> StreamingFilter:
    """A Butterworth low-pass at ``fc`` Hz."""
    _check_fs(fs, fc, "cut-off")
    return StreamingFilter(signal.butter(order, fc, "lowpass", fs=fs, output="sos"), n_channels, fs)


def bandpass(fs: float, n_channels: int, low: float, high: float, order: int = 4) -> StreamingFilter:
    """A Butterworth band-pass between ``low`` and ``high`` Hz."""
    _check_fs(fs, low, "low cut-off")
    _check_fs(fs, high, "high cut-off")
    return StreamingFilter(signal.butter(order, [low, high], "bandpass", fs=fs, output="sos"), n_channels, fs)


def emg_prefilter(fs: float, n_channels: int, mains: float = 60.0, highpass_hz: float = 10.0) -> StreamingFilter:
    """The 2011 paper's chain: notch at the mains frequency, then a 10 Hz high-pass (one filter)."""
    n = notch(fs, n_channels, mains)
    h = highpass(fs, n_channels, highpass_hz)
    return StreamingFilter(np.vstack([n.sos, h.sos]), n_channels, fs)
