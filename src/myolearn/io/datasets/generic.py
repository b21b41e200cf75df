"""Any recording in a CSV file: named columns, a time column or a rate."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..recording import Recording, RecordingError
from ._common import _need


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
