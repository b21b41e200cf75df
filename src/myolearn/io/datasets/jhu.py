"""The JHU NTX 2023 recordings."""

from __future__ import annotations

import csv
from datetime import datetime
from pathlib import Path

import numpy as np

from ..recording import Recording, RecordingError
from ._common import _need


def _clock(s: str) -> float:
    """'12:25:17.533' (a 12-hour clock: 12 means 0) -> seconds of the day."""
    h, m, sec = s.split(":")
    return (int(h) % 12) * 3600 + int(m) * 60 + float(sec)


def load_jhu_ntx(folder: str | Path) -> Recording:
    """JHU NTX 2023: the Myo EMG log (irregular, ~54 rows/s) with five finger angles from a webcam hand
    tracker (~17 Hz), on the EMG's timestamps over the span both cover.

    The EMG log's ``time`` is a 12-hour clock without a date; the tracker's
    ``timestamp`` is a full date-time; both are mapped to seconds of the day
    (``metadata["clock_note"]``) and the angles interpolated linearly onto the
    EMG samples.
    """
    d = _need(folder)
    emg_f = sorted(d.glob("EMG_data_*.csv"))
    mp_f = sorted(d.glob("mediapipe_*.csv"))
    if not emg_f or not mp_f:
        raise RecordingError(d, "expected EMG_data_*.csv and mediapipe_*.csv")
    et, ev = [], []
    with open(emg_f[0], newline="") as f:
        r = csv.reader(f)
        header = next(r)
        if header[0] != "time" or len(header) != 9:
            raise RecordingError(emg_f[0], f"unexpected header {header}", 1)
        for i, row in enumerate(r, 2):
            try:
                et.append(_clock(row[0]))
                ev.append([float(v) for v in row[1:9]])
            except (ValueError, IndexError) as e:
                raise RecordingError(emg_f[0], f"bad row ({e})", i) from e
    mt, mv = [], []
    with open(mp_f[0], newline="") as f:
        r = csv.reader(f)
        header = next(r)
        if header[0] != "timestamp":
            raise RecordingError(mp_f[0], f"unexpected header {header}", 1)
        names = header[1:]
        for i, row in enumerate(r, 2):
            try:
                t = datetime.strptime(row[0], "%d/%m/%y %H:%M:%S.%f")
                mt.append(t.hour * 3600 + t.minute * 60 + t.second + t.microsecond / 1e6)
                mv.append([float(v) for v in row[1:]])
            except (ValueError, IndexError) as e:
                raise RecordingError(mp_f[0], f"bad row ({e})", i) from e
    et, ev, mt, mv = np.array(et), np.array(ev), np.array(mt), np.array(mv)
    order = np.argsort(et, kind="stable")
    et, ev = et[order], ev[order]
    lo, hi = max(et[0], mt[0]), min(et[-1], mt[-1])
    if hi <= lo:
        raise RecordingError(d, "the EMG log and the hand tracker do not overlap in time")
    keep = (et >= lo) & (et <= hi)
    t = et[keep]
    angles = np.stack([np.interp(t, mt, mv[:, j]) for j in range(mv.shape[1])], axis=1)
    return Recording(
        np.hstack([ev[keep], angles]),
        [f"emg{i + 1}" for i in range(8)] + names,
        ["a.u."] * 8 + ["deg"] * len(names),
        ["emg"] * 8 + ["angle"] * len(names),
        rate=float((len(t) - 1) / (t[-1] - t[0])),
        timestamps=t - t[0],
        metadata={
            "file": [str(emg_f[0]), str(mp_f[0])],
            "dataset": "jhu_ntx2023",
            "overlap_s": float(hi - lo),
            "clock_note": "EMG time read as a 12-hour clock",
            "tracker_rate_hz": float((len(mt) - 1) / (mt[-1] - mt[0])),
        },
    )
