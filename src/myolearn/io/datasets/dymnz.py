"""The dymnz wrist recordings (EMG with a wrist angle)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..recording import Recording, RecordingError
from ._common import _need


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
