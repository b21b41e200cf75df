"""The Bento Arm's logs (joint positions, velocities and loads)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..recording import Recording, RecordingError
from ._common import _need
from .generic import load_csv


def load_bento_log(path: str | Path, rate: float = 300.0) -> Recording:
    """A Bento Arm servo log: 5 positions per row, raw Dynamixel counts (0..4095) or normalised 0..1.

    No timestamps: ``rate`` is the logger's target (about 300 Hz).
    """
    p = _need(path)
    rec = load_csv(p, rate=rate, header=False, kind="position")
    if rec.data.shape[1] != 5:
        raise RecordingError(p, f"expected 5 servo positions per row, got {rec.data.shape[1]}")
    raw = rec.data.max() > 1.0
    lo, hi = (0, 4095) if raw else (0.0, 1.0)
    if rec.data.min() < lo or rec.data.max() > hi:
        row = int(np.argwhere((rec.data < lo) | (rec.data > hi))[0][0]) + 1
        raise RecordingError(p, f"position outside [{lo}, {hi}]", row)
    rec.channels = ["shoulder_rotation", "elbow", "wrist_rotation", "wrist_flexion", "hand"]
    rec.units = ["counts" if raw else "fraction"] * 5
    rec.metadata.update({"dataset": "bento_arm_logs", "scale": "dynamixel counts" if raw else "normalised 0..1"})
    return rec
