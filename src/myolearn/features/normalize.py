"""Input normalisation to [0, 1] by known ranges (the papers' "normalised to
their minimum and maximum possible values")."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["RangeNormalizer"]


class RangeNormalizer:
    """Scale each input linearly from ``[low, high]`` to ``[0, 1]``, clipping and counting.

    Parameters
    ----------
    ranges : sequence of (low, high), one per input, in the inputs' own units.

    Attributes
    ----------
    clip_counts : ndarray of int64
        Per input, how many values fell outside the range and were clipped.
    """

    def __init__(self, ranges: Sequence[tuple[float, float]]) -> None:
        r = np.asarray(ranges, dtype=np.float64)
        if r.ndim != 2 or r.shape[1] != 2:
            raise ValueError(f"ranges must be (low, high) pairs, got shape {r.shape}")
        bad = ~(np.isfinite(r).all(axis=1) & (r[:, 1] > r[:, 0]))
        if bad.any():
            j = int(np.flatnonzero(bad)[0])
            raise ValueError(f"range of input {j} must be finite with high > low, got {tuple(r[j])}")
        self.low = r[:, 0].copy()
        self.span = r[:, 1] - r[:, 0]
        self.clip_counts = np.zeros(len(r), dtype=np.int64)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Normalise ``x`` of shape (n_inputs,) or (T, n_inputs); NaN/inf raise ValueError."""
        x = np.asarray(x, dtype=np.float64)
        if x.shape[-1] != len(self.low):
            raise ValueError(f"expected {len(self.low)} inputs in the last axis, got shape {x.shape}")
        finite = np.isfinite(x)
        if not finite.all():
            pos = np.argwhere(~finite)[0]
            raise ValueError(f"input {int(pos[-1])} is not finite at position {tuple(int(p) for p in pos)}")
        u = (x - self.low) / self.span
        out = (u < 0.0) | (u > 1.0)
        self.clip_counts += out.reshape(-1, len(self.low)).sum(axis=0)
        return np.clip(u, 0.0, 1.0)
