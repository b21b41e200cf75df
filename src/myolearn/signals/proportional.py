"""Linear proportional myoelectric control (the 2013 paper's user-controlled joints).

A channel pair's difference ``d = s_a - s_b`` (mean absolute values,
normalised) becomes a joint velocity::

    v = 0                                   if |d| <= threshold   (dead zone)
    v = sign(d) * gain * (|d| - threshold)  otherwise, saturated at +-max_velocity

as in conventional two-site proportional control (Pilarski et al. 2012,
2013): the agonist moves the joint one way, the antagonist the other, and
co-contraction or rest inside the dead zone holds it still.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ProportionalControl"]


@dataclass(frozen=True)
class ProportionalControl:
    """Map a channel-pair difference to a joint velocity (units of ``max_velocity``, e.g. rad/s).

    Parameters
    ----------
    threshold : float
        Dead zone on |difference| (same units as the difference).
    gain : float
        Velocity per unit of difference beyond the dead zone.
    max_velocity : float
        Saturation.
    """

    threshold: float = 0.1
    gain: float = 2.0
    max_velocity: float = 1.0

    def __post_init__(self) -> None:
        if self.threshold < 0 or self.gain < 0 or self.max_velocity <= 0:
            raise ValueError("threshold and gain must be >= 0 and max_velocity > 0")

    def __call__(self, difference: float | np.ndarray) -> float | np.ndarray:
        d = np.asarray(difference, dtype=np.float64)
        if not np.isfinite(d).all():
            raise ValueError("proportional control input is not finite")
        mag = np.clip(self.gain * (np.abs(d) - self.threshold), 0.0, self.max_velocity)
        v = np.sign(d) * mag
        return float(v) if v.ndim == 0 else v
