"""The Myo armband readings (myo_readings): eight gestures, per participant and session."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..recording import Recording, RecordingError
from ._common import _need

MYO_GESTURES = {
    0: "rest",
    1: "flexion",
    2: "extension",
    3: "radial deviation",
    4: "ulnar deviation",
    5: "pronation",
    6: "supination",
    7: "fist",
}


# ---------------------------------------------------------------------------- myo readings
def load_myo_readings(path: str | Path) -> Recording:
    """One myo-readings-dataset file: 8 Myo channels (signed bytes) and a gesture label per row, ~200 Hz."""
    p = _need(path)
    try:
        arr = np.loadtxt(p, delimiter=",", dtype=np.int64, ndmin=2)
    except ValueError as e:
        line = _first_bad_line(p, 9)
        raise RecordingError(p, f"expected 9 integers per row ({e})", line) from e
    if arr.shape[1] != 9:
        raise RecordingError(p, f"expected 9 columns (8 EMG + label), got {arr.shape[1]}")
    emg, labels = arr[:, :8], arr[:, 8]
    if emg.min() < -128 or emg.max() > 127:
        row = int(np.argwhere((emg < -128) | (emg > 127))[0][0]) + 1
        raise RecordingError(p, "EMG outside the Myo's signed-byte range [-128, 127]", row)
    if not np.isin(labels, list(MYO_GESTURES)).all():
        row = int(np.flatnonzero(~np.isin(labels, list(MYO_GESTURES)))[0]) + 1
        raise RecordingError(p, f"label outside 0-7: {labels[row - 1]}", row)
    session = p.parent.name
    return Recording(
        emg.astype(np.float64),
        [f"emg{i + 1}" for i in range(8)],
        ["a.u."] * 8,
        ["emg"] * 8,
        rate=200.0,
        labels=labels,
        metadata={
            "file": str(p),
            "dataset": "myo_readings",
            "session": session,
            "gesture": MYO_GESTURES.get(int(p.stem)) if p.stem.isdigit() else None,
        },
    )


def load_myo_session(folder: str | Path, gestures=range(8)) -> Recording:
    """All gesture files of one session folder (e.g. ``_readings_right_hand/12345-1``), concatenated."""
    d = _need(folder)
    parts = [load_myo_readings(d / f"{g}.txt") for g in gestures]
    rec = Recording.concatenate(parts)
    rec.metadata["session"] = d.name
    return rec


def _first_bad_line(p: Path, n_fields: int) -> int | None:
    with open(p, encoding="utf-8", errors="replace") as f:
        for i, line in enumerate(f, 1):
            parts = line.strip().split(",")
            if len(parts) != n_fields:
                return i
            try:
                [float(v) for v in parts]
            except ValueError:
                return i
    return None
