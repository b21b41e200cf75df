"""Discounted returns of a recorded signal: what a GVF's prediction should have been.

``G_t = c_{t+1} + gamma c_{t+2} + gamma^2 c_{t+3} + ...``, computed backwards
from the recorded future (``G_t = c_{t+1} + gamma G_{t+1}``), with the
recording's end as the horizon (``G_{T-1} = 0``). ``G * (1 - gamma)`` is on
the signal's own scale, as the papers' normalised predictions ``P (1 - gamma)``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["discounted_returns"]


def discounted_returns(c: np.ndarray, gamma: float) -> np.ndarray:
    """The discounted return ``G_t`` of the cumulant ``c`` (T,) from each step t (see the module docstring)."""
    c = np.asarray(c, dtype=np.float64)
    if c.ndim != 1:
        raise ValueError(f"the cumulant must be one signal (T,), got shape {c.shape}")
    if not 0 <= gamma <= 1:
        raise ValueError(f"gamma must be in [0, 1], got {gamma}")
    if not np.isfinite(c).all():
        first = int(np.flatnonzero(~np.isfinite(c))[0])
        raise ValueError(f"the cumulant holds non-finite values (first at step {first})")
    from scipy.signal import lfilter  # here: scipy.signal costs 60 MB and 0.5 s at import, the learners none of it

    G = np.zeros(len(c))
    if len(c) > 1:  # G_t = c_{t+1} + gamma G_{t+1}: a first-order filter run backwards over c_1 .. c_{T-1}
        G[:-1] = lfilter([1.0], [1.0, -gamma], c[:0:-1])[::-1]
    return G
