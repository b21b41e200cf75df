"""The MATLAB sets: NinaPro DB1 and the mythesis force recordings."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..recording import Recording, RecordingError
from ._common import _need


def _loadmat(p: Path) -> dict:
    from scipy.io import loadmat

    try:
        return loadmat(p)
    except Exception as e:  # scipy raises several types for truncated or foreign files
        raise RecordingError(p, f"not a readable MATLAB file ({e})") from e


def load_ninapro(path: str | Path) -> Recording:
    """NinaPro DB1 (``S*_A1_E*.mat``): 10 Otto Bock electrodes (already rectified and smoothed) and 22
    CyberGlove values (raw counts), 100 Hz; labels are ``restimulus`` (0 rest), repetitions in extras."""
    p = _need(path)
    m = _loadmat(p)
    for k in ("emg", "glove", "restimulus", "rerepetition"):
        if k not in m:
            raise RecordingError(p, f"missing variable {k!r} (a NinaPro DB1 file has emg, glove, restimulus, ...)")
    emg, glove = np.asarray(m["emg"], float), np.asarray(m["glove"], float)
    if emg.shape[0] != glove.shape[0]:
        raise RecordingError(p, f"emg has {emg.shape[0]} rows but glove {glove.shape[0]}")
    data = np.hstack([emg, glove])
    extras = {
        k: np.asarray(m[k]).ravel().astype(np.int64) for k in ("stimulus", "repetition", "rerepetition") if k in m
    }
    return Recording(
        data,
        [f"emg{i + 1}" for i in range(emg.shape[1])] + [f"glove{i + 1}" for i in range(22)],
        ["a.u."] * emg.shape[1] + ["counts"] * glove.shape[1],
        ["emg"] * emg.shape[1] + ["glove"] * glove.shape[1],
        rate=100.0,
        labels=np.asarray(m["restimulus"]).ravel(),
        extras=extras,
        metadata={
            "file": str(p),
            "dataset": "ninapro_db1",
            "subject": int(m["subject"].ravel()[0]) if "subject" in m else None,
        },
    )


def load_mythesis(path: str | Path) -> Recording:
    """My_Thesis grip-force recordings: 8 Myo channels and force, rate 1/Ts (200 Hz; Ts = 0.005 s where a
    file does not store it).

    EMG is stored either as int16 in -128..127 or divided by 128, and force as
    raw counts or 0..1, depending on the file; both are kept as stored and
    the scale is reported in ``metadata["emg_scale"]``.
    """
    p = _need(path)
    m = _loadmat(p)
    for k in ("emg", "Force"):
        if k not in m:
            raise RecordingError(p, f"missing variable {k!r} (expected emg and Force)")
    emg = np.asarray(m["emg"], dtype=np.float64)
    force = np.asarray(m["Force"], dtype=np.float64).ravel()
    ts = float(np.asarray(m["Ts"]).ravel()[0]) if "Ts" in m else 0.005  # files without Ts: the README's 5 ms
    if emg.ndim != 2 or emg.shape[1] != 8:
        emg = emg.T if emg.ndim == 2 and emg.shape[0] == 8 else emg
    if emg.shape[1] != 8:
        raise RecordingError(p, f"emg should have 8 channels, got shape {emg.shape}")
    n = min(len(force), emg.shape[0])
    scale = "divided by 128" if np.abs(emg).max() <= 1.0 else "int8 counts"
    return Recording(
        np.hstack([emg[:n], force[:n, None]]),
        [f"emg{i + 1}" for i in range(8)] + ["force"],
        ["a.u."] * 8 + ["a.u."],
        ["emg"] * 8 + ["force"],
        rate=1.0 / ts,
        metadata={
            "file": str(p),
            "dataset": "mythesis_force",
            "emg_scale": scale,
            "force_range": [float(force.min()), float(force.max())],
            "Ts_in_file": "Ts" in m,
            "trimmed_to": n,
        },
    )
