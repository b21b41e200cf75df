"""Benchmark of LibEMG's features (``myolearn bench``).

* ``features_all_8ch_2khz_x_realtime``: every feature of :data:`~myolearn.signals.features.FEATURES` over
  8 channels at 2 kHz, windows of 200 ms (400 samples) every 50 ms (100 samples), offline
  (:func:`~myolearn.signals.features.extract`): seconds of signal per second of compute, the median over
  the repeats. The details hold the same through the causal stream
  (:class:`~myolearn.signals.streaming_features.StreamingFeatures`, fed 10 samples (5 ms) at a time), the
  compute per emitted window, each feature's share of the time and each LibEMG group's factor of real time.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from .core import Figure

__all__ = ["bench_features", "features_plan"]

FS, CHANNELS = 2000.0, 8
WINDOW, INCREMENT = 400, 100  # 200 ms every 50 ms at 2 kHz
PARAMS = {"MNF_fs": FS, "MDF_fs": FS, "SM_fs": FS}


def synthetic_emg(seconds: float, seed: int = 0) -> np.ndarray:
    """(n, 8) EMG-like samples: Gaussian noise whose amplitude follows slow contractions (0.5 Hz), volts."""
    rng = np.random.default_rng(seed)
    n = int(seconds * FS)
    t = np.arange(n) / FS
    envelope = 1e-4 * (1.2 + np.sin(2 * np.pi * 0.5 * t[:, None] + np.arange(CHANNELS)))
    return envelope * rng.normal(size=(n, CHANNELS))


def bench_features(repeats: int, seconds: float) -> Figure:
    """All features over 8 channels at 2 kHz, as a factor of real time (higher is better)."""
    from ..signals.features import FEATURE_GROUPS, FEATURES, extract
    from ..signals.streaming_features import StreamingFeatures

    names = list(FEATURES)
    x = synthetic_emg(seconds)
    extract(x[: 2 * WINDOW], names, WINDOW, INCREMENT, PARAMS)  # compile the numba kernels
    offline, live = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        extract(x, names, WINDOW, INCREMENT, PARAMS)
        offline.append(seconds / (time.perf_counter() - t0))
        stream = StreamingFeatures(names, WINDOW, INCREMENT, CHANNELS, PARAMS)
        t0 = time.perf_counter()
        for i in range(0, x.shape[0], 10):
            stream(x[i : i + 10])
        live.append(seconds / (time.perf_counter() - t0))
    n_windows = (x.shape[0] - WINDOW) // INCREMENT + 1
    share = {}
    for n in names:
        t0 = time.perf_counter()
        extract(x, [n], WINDOW, INCREMENT, PARAMS)
        share[n] = time.perf_counter() - t0
    total = sum(share.values())
    return Figure(
        "features_all_8ch_2khz_x_realtime",
        "x real time",
        float(np.median(offline)),
        float(np.min(offline)),
        float(np.max(offline)),
        target=5.0,  # all of them on a fifth of a core at most: the live loop, learner and arm share it
        details={
            "features": len(names),
            "channels": CHANNELS,
            "rate_hz": FS,
            "window_samples": WINDOW,
            "increment_samples": INCREMENT,
            "signal_seconds": seconds,
            "windows": n_windows,
            "streaming_x_realtime_median": float(np.median(live)),
            "streaming_chunk_samples": 10,
            "ms_per_window_offline": 1e3 * seconds / float(np.median(offline)) / n_windows,
            "share_of_time": {n: round(v / total, 4) for n, v in sorted(share.items(), key=lambda kv: -kv[1])},
            "groups_x_realtime": {g: round(seconds / sum(share[n] for n in m), 1) for g, m in FEATURE_GROUPS.items()},
        },
    )


def features_plan(quick: bool) -> list[tuple[str, Callable[[], Figure]]]:
    """``bench.py``'s entry (``quick``: 3 repeats of 5 s of signal instead of 7 of 20 s)."""
    return [("features_all_8ch_2khz_x_realtime", lambda: bench_features(3 if quick else 7, 5.0 if quick else 20.0))]
