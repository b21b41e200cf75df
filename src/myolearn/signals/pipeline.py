"""A causal EMG pipeline for live use: raw samples -> smoothed channels -> differential features.

Each block of raw samples (n, channels), as an LSL inlet or a recording
delivers them, goes through, in order:

1. optionally a mains notch and a 10 Hz high-pass (:func:`emg_prefilter`;
   for raw EMG sampled at 500 Hz or more);
2. the 2011 paper's rectify-and-average ``m <- (1 - tau) m + tau |x|`` per
   sample (:class:`Smoother`);
3. optionally a calibration (:class:`Calibration`): each channel mapped to
   [0, 1] between its rest level and its maximal contraction (values outside
   are clipped and counted);
4. differential pairs ``s_k = (m_a - m_b) / scale_k`` (:func:`differential`).

The smoothing constant ``tau`` is per sample of the source's rate. The 2011
paper's ``tau = 0.05`` was per raw sample at 2 kHz (a 10 ms time constant);
:func:`tau_for` gives the ``tau`` with the same time constant at another rate
(on the Myo's 200 Hz: ``1 - 0.95 ** 10 = 0.401``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .emg import Calibration, Smoother, differential
from .filters import emg_prefilter

__all__ = ["EMGPipeline", "tau_for", "calibrate"]


def tau_for(rate: float, tau: float = 0.05, at: float = 2000.0) -> float:
    """The smoothing ``tau`` at ``rate`` Hz with the time constant of ``tau`` at ``at`` Hz."""
    if not (rate > 0 and at > 0 and 0 < tau <= 1):
        raise ValueError(f"rate and at must be > 0 Hz and tau in (0, 1], got {rate}, {at}, {tau}")
    return float(1.0 - (1.0 - tau) ** (at / rate))


class EMGPipeline:
    """Raw EMG blocks to smoothed channels and differential features (see the module docstring).

    Parameters
    ----------
    n_channels : raw channels.
    rate : their sample rate (Hz).
    pairs : (agonist, antagonist) channel numbers of each feature.
    tau : smoothing per sample.
    scale : divisor of each feature (default 1).
    prefilter : notch and high-pass first.
    mains : 50 or 60 Hz.
    calibration : a :class:`Calibration` with ``low`` and ``high`` set, or None.
    """

    def __init__(
        self,
        n_channels: int,
        rate: float,
        pairs: Sequence[tuple[int, int]],
        tau: float = 0.05,
        scale: Sequence[float] | None = None,
        prefilter: bool = False,
        mains: float = 60.0,
        calibration: Calibration | None = None,
    ) -> None:
        self.n_channels, self.rate = int(n_channels), float(rate)
        self.pairs = [(int(a), int(b)) for a, b in pairs]
        for a, b in self.pairs:
            if not (0 <= a < self.n_channels and 0 <= b < self.n_channels):
                raise ValueError(f"pair {[a, b]} names a channel outside 0..{self.n_channels - 1}")
        self.scale = np.ones(len(self.pairs)) if scale is None else np.asarray(scale, dtype=np.float64)
        if self.scale.shape != (len(self.pairs),) or not (self.scale > 0).all():
            raise ValueError(f"scale must be one positive number per pair, got {scale}")
        self.filter = emg_prefilter(self.rate, self.n_channels, mains=mains) if prefilter else None
        self.smoother = Smoother(self.n_channels, tau)
        self.calibration = calibration
        self.channels = np.zeros(self.n_channels)
        self.features = np.zeros(len(self.pairs))

    def __call__(self, block: np.ndarray) -> np.ndarray:
        """Feed a block (n, channels) (n may be 0: the values are held); returns the features (a view)."""
        x = np.asarray(block, dtype=np.float64)
        if x.ndim == 1:
            x = x[None, :]
        if x.shape[0] == 0:
            return self.features
        if x.shape[1] != self.n_channels:
            raise ValueError(f"expected EMG samples of {self.n_channels} channels, got shape {x.shape}")
        if self.filter is not None:
            x = self.filter(x)
        m = self.smoother(x)[-1]
        if self.calibration is not None:
            m = self.calibration(m)
        self.channels[:] = m
        self.features[:] = differential(m, self.pairs) / self.scale
        return self.features

    def describe(self) -> dict[str, Any]:
        cal = self.calibration
        return {
            "channels": self.n_channels,
            "rate_hz": self.rate,
            "pairs": [list(p) for p in self.pairs],
            "tau": self.smoother.tau,
            "scale": self.scale.tolist(),
            "prefilter": self.filter is not None,
            "calibration": None if cal is None else {"low": cal.low.tolist(), "high": cal.high.tolist()},
        }


def calibrate(rest: np.ndarray, contractions: Mapping[int, np.ndarray], percentile: float = 95.0) -> Calibration:
    """A :class:`Calibration` from smoothed channels recorded at rest and during each channel's contraction.

    ``rest``: (n, channels) smoothed values while the person relaxes; the
    rest level is each channel's median. ``contractions``: channel ->
    (n, channels) smoothed values while that channel's muscle contracts as
    hard as it can; its maximum is that channel's ``percentile`` there (robust
    to a spike). A channel whose maximum is not above its rest level raises
    ``ValueError`` naming it (the electrode sees no contraction).
    """
    rest = np.atleast_2d(np.asarray(rest, dtype=np.float64))
    n = rest.shape[1]
    cal = Calibration(n)
    cal.observe(rest)  # the stage's own checks (shape, finite rows)
    low = np.median(rest, axis=0)
    high = low.copy()
    missing = sorted(set(range(n)) - set(contractions))
    if missing:
        raise ValueError(f"no contraction recorded for channel(s) {missing}")
    for c, x in contractions.items():
        x = np.atleast_2d(np.asarray(x, dtype=np.float64))
        if x.shape[1] != n or not len(x):
            raise ValueError(f"contraction of channel {c}: expected (n, {n}) samples, got {x.shape}")
        high[c] = np.percentile(x[:, c], percentile)
        if not high[c] > low[c]:
            raise ValueError(
                f"channel {c}: its contraction ({high[c]:.4g}) is not above its rest level "
                f"({low[c]:.4g}); check the electrode"
            )
    cal.low, cal.high = low, high
    return cal
