"""Loaders for the public recordings in ``shared/data`` (see its README) and for generic CSV.

Every loader returns a :class:`~myolearn.io.Recording` and raises
:class:`~myolearn.io.RecordingError` naming the file (and line) it cannot
parse. Lines it skips on purpose are counted in the metadata.

:func:`data_root` finds the folder: ``$MYOLEARN_DATA`` or ``../shared/data``
beside the checkout.
"""

from __future__ import annotations

import csv
import os
import re
from datetime import datetime
from pathlib import Path

import numpy as np

from .recording import Recording, RecordingError

__all__ = [
    "data_root",
    "load_dymnz",
    "load_myo_readings",
    "load_myo_session",
    "load_ninapro",
    "load_mythesis",
    "load_jhu_ntx",
    "load_libemg_onesubject",
    "load_libemg_stream",
    "load_libemg_reference",
    "load_bento_log",
    "load_csv",
    "LIBEMG_CLASSES",
    "MYO_GESTURES",
]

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
#: LibEMG's OneSubjectMyoDataset classes, in the order of its C_<k> file names
LIBEMG_CLASSES = {0: "hand close", 1: "hand open", 2: "no motion", 3: "wrist extension", 4: "wrist flexion"}


def data_root() -> Path:
    """``$MYOLEARN_DATA``, else ``shared/data`` two levels above this package's source checkout."""
    env = os.environ.get("MYOLEARN_DATA")
    if env:
        return Path(env)
    here = Path(__file__).resolve()
    for parent in here.parents:
        cand = parent.parent / "shared" / "data"
        if (parent / "pyproject.toml").exists() and cand.is_dir():
            return cand
    return Path.cwd().parent / "shared" / "data"


def _need(path: str | Path) -> Path:
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"{p}: no such file or folder")
    return p


# ---------------------------------------------------------------------------- dymnz wrist
def load_dymnz(path: str | Path, spike_deg: float = 60.0) -> Recording:
    """dymnz/sEMG wrist recording: 4 raw EMG channels (12-bit ADC, about 2048 at rest) and two wrist angles.

    Rows are ``ch1,ch2,ch3,ch4,flex_ext_deg,pro_sup_deg,`` at about 460 Hz.
    Channels (exp_10.md): CH1 pronator teres, CH2 supinator, CH3 flexor carpi
    radialis, CH4 extensor carpi ulnaris. Cleaning, counted in ``metadata``:

    * malformed lines (wrong field count, non-numbers) are skipped;
    * an angle of exactly 0 means "no new reading": filled by linear
      interpolation between readings (held at the ends);
    * spikes (a reading more than ``spike_deg`` degrees from the median of its
      neighbourhood, the ~107 degree glitches) are dropped and filled the same way.

    The sign convention written in exp_10.md is the opposite of the data's
    (see the data README); angles are kept as recorded.
    """
    p = _need(path)
    rows, bad = [], []
    with open(p, encoding="utf-8", errors="replace") as f:
        for i, line in enumerate(f, 1):
            parts = line.strip().split(",")
            if parts and parts[-1] == "":
                parts = parts[:-1]
            if len(parts) != 6:
                bad.append(i)
                continue
            try:
                rows.append([float(v) for v in parts])
            except ValueError:
                bad.append(i)
    if not rows:
        raise RecordingError(p, "no parsable rows (expected ch1,ch2,ch3,ch4,flex_ext_deg,pro_sup_deg,)")
    d = np.array(rows)
    filled, spikes = {}, {}
    for j, name in ((4, "flex_ext_deg"), (5, "pro_sup_deg")):
        a = d[:, j].copy()
        missing = a == 0.0
        valid = np.flatnonzero(~missing)
        spike = np.zeros(len(a), dtype=bool)
        if len(valid) > 5:
            from scipy.ndimage import median_filter

            # mirror, not nearest: a spike on the first row must not be padded into its own window
            med = median_filter(a[valid], size=9, mode="mirror")
            spike[valid[np.abs(a[valid] - med) > spike_deg]] = True
        gap = missing | spike
        good = np.flatnonzero(~gap)
        if len(good) == 0:
            a[:] = 0.0
        else:
            a[gap] = np.interp(np.flatnonzero(gap), good, a[good])
        d[:, j] = a
        filled[name], spikes[name] = int(missing.sum()), int(spike.sum())
    return Recording(
        d,
        ["ch1_pronator_teres", "ch2_supinator", "ch3_fcr", "ch4_ecu", "flex_ext", "pro_sup"],
        ["adc"] * 4 + ["deg", "deg"],
        ["emg"] * 4 + ["angle", "angle"],
        rate=460.0,
        metadata={
            "file": str(p),
            "dataset": "dymnz_wrist",
            "malformed_lines": bad,
            "zero_readings_filled": filled,
            "spikes_dropped": spikes,
            "rate_note": "about 460 Hz (authors' estimate; no timestamps)",
            "pattern": {
                "1": "fixed amplitude and interval",
                "2": "variable interval",
                "3": "variable amplitude and interval",
            }.get(p.stem.rsplit("_", 1)[-1]),
        },
    )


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


# ---------------------------------------------------------------------------- MATLAB sets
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


# ---------------------------------------------------------------------------- JHU NTX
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


# ---------------------------------------------------------------------------- LibEMG
_RC = re.compile(r"R_(\d+)_C_(\d+)(?:_EMG)?\.csv$")


def load_libemg_onesubject(root: str | Path, trials=None) -> Recording:
    """LibEMG's OneSubjectMyoDataset: every ``trial_k/R_r_C_c.csv`` (8 channels, 200 Hz) concatenated,
    labelled by class ``c`` (:data:`LIBEMG_CLASSES`), with trial and repetition in extras."""
    d = _need(root)
    parts = []
    for td in sorted(d.glob("trial_*"), key=lambda q: int(q.name.split("_")[1])):
        k = int(td.name.split("_")[1])
        if trials is not None and k not in trials:
            continue
        for f in sorted(td.glob("R_*_C_*.csv")):
            m = _RC.search(f.name)
            x = load_csv(f, rate=200.0, header=False, kind="emg")
            n = x.n_samples
            x.labels = np.full(n, int(m.group(2)))
            x.extras = {"trial": np.full(n, k), "repetition": np.full(n, int(m.group(1)))}
            parts.append(x)
    if not parts:
        raise RecordingError(d, "no trial_*/R_*_C_*.csv files")
    rec = Recording.concatenate(parts)
    rec.metadata.update({"dataset": "libemg_onesubjectmyo", "classes": LIBEMG_CLASSES})
    return rec


def load_libemg_stream(root: str | Path) -> Recording:
    """The OneSubjectMyoDataset's continuous stream (``stream/raw_emg.csv``)."""
    return load_csv(_need(root) / "stream" / "raw_emg.csv", rate=200.0, header=False, kind="emg")


def load_libemg_reference(root: str | Path) -> tuple[Recording, dict[str, np.ndarray]]:
    """LibEMG's feature test data: the Myo recording and its MATLAB feature values (``matlab_*.csv``)."""
    d = _need(root)
    rec = load_csv(d / "emg_data_myo.csv", rate=200.0, header=False, kind="emg")
    feats = {f.stem[len("matlab_") :]: np.loadtxt(f, delimiter=",", ndmin=2) for f in sorted(d.glob("matlab_*.csv"))}
    return rec, feats


# ---------------------------------------------------------------------------- Bento Arm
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


# ---------------------------------------------------------------------------- generic
def load_csv(
    path: str | Path,
    rate: float | None = None,
    *,
    header: bool | None = None,
    time_column: str | None = None,
    label_column: str | None = None,
    kind: str = "emg",
    delimiter: str = ",",
) -> Recording:
    """A numeric CSV: one column per channel, optional header, time and label columns.

    Parameters
    ----------
    rate : sample rate in Hz (needed unless ``time_column`` gives timestamps in s).
    header : whether the first line names the columns (None: guess from whether it parses as numbers).
    time_column, label_column : names of columns holding time (s) and integer labels.
    kind : the kind given to every other column.

    Raises RecordingError naming the line of the first row that is not numeric
    or has the wrong number of fields.
    """
    p = _need(path)
    with open(p, newline="", encoding="utf-8", errors="replace") as f:
        rows = list(csv.reader(f, delimiter=delimiter))
    rows = [r[:-1] if r and r[-1] == "" else r for r in rows]
    if not rows:
        raise RecordingError(p, "empty file")

    def numeric(r):
        try:
            [float(v) for v in r]
            return True
        except ValueError:
            return False

    if header is None:
        header = not numeric(rows[0])
    names = [h.strip() for h in rows[0]] if header else [f"ch{i + 1}" for i in range(len(rows[0]))]
    body = rows[1:] if header else rows
    start = 2 if header else 1
    values = np.empty((len(body), len(names)))
    for i, r in enumerate(body):
        if len(r) != len(names):
            raise RecordingError(p, f"expected {len(names)} fields, got {len(r)}", start + i)
        try:
            values[i] = [float(v) for v in r]
        except ValueError as e:
            raise RecordingError(p, f"not a number ({e})", start + i) from e
    ts = labels = None
    keep = list(range(len(names)))
    if time_column is not None:
        if time_column not in names:
            raise RecordingError(p, f"no column {time_column!r}; columns are {names}")
        j = names.index(time_column)
        ts = values[:, j] - values[0, j]
        keep.remove(j)
    if label_column is not None:
        if label_column not in names:
            raise RecordingError(p, f"no column {label_column!r}; columns are {names}")
        j = names.index(label_column)
        labels = values[:, j].astype(np.int64)
        keep.remove(j)
    if rate is None and ts is None:
        raise ValueError(f"{p}: give the sample rate (no time column)")
    if rate is None and len(ts) > 1:
        rate = float((len(ts) - 1) / (ts[-1] - ts[0]))
    return Recording(
        values[:, keep],
        [names[j] for j in keep],
        ["a.u."] * len(keep),
        [kind] * len(keep),
        rate=rate,
        timestamps=ts,
        labels=labels,
        metadata={"file": str(p)},
    )
