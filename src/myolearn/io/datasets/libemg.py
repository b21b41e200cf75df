"""LibEMG's one-subject Myo dataset and its MATLAB reference features."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..recording import Recording, RecordingError
from ._common import _need
from .generic import load_csv

#: LibEMG's OneSubjectMyoDataset classes, in the order of its C_<k> file names
LIBEMG_CLASSES = {0: "hand close", 1: "hand open", 2: "no motion", 3: "wrist extension", 4: "wrist flexion"}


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
