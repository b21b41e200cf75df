"""One type for every recording: named channels with units and kinds, a sample
rate or timestamps, labels, per-sample extras, and metadata."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["Recording", "RecordingError"]


class RecordingError(ValueError):
    """A file that cannot be read as a recording: names the file, the line (if any) and the problem."""

    def __init__(self, path: str | Path, problem: str, line: int | None = None) -> None:
        self.path, self.line, self.problem = Path(path), line, problem
        where = f"{self.path}" + (f", line {line}" if line is not None else "")
        super().__init__(f"{where}: {problem}")


@dataclass
class Recording:
    """Samples of named channels over time.

    Attributes
    ----------
    data : float64 array (n_samples, n_channels)
    channels : channel names
    units : one unit string per channel (e.g. "adc", "deg", "rad", "N", "a.u.")
    kinds : one kind per channel: "emg" for muscle signals, otherwise what
        the channel measures ("angle", "force", "glove", "position", ...)
    rate : sample rate in Hz (nominal, if timestamps are given too)
    timestamps : optional (n_samples,) seconds from the start, for irregular sampling
    labels : optional (n_samples,) integer class labels (0 rest / no motion)
    extras : per-sample arrays that are not channels (repetition numbers, ...)
    metadata : free-form facts about the source (file, subject, notes)
    """

    data: np.ndarray
    channels: list[str]
    units: list[str]
    kinds: list[str]
    rate: float | None = None
    timestamps: np.ndarray | None = None
    labels: np.ndarray | None = None
    extras: dict[str, np.ndarray] = field(default_factory=dict)
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.data = np.asarray(self.data, dtype=np.float64)
        if self.data.ndim != 2:
            raise ValueError(f"data must be (n_samples, n_channels), got shape {self.data.shape}")
        n, c = self.data.shape
        for name, v in (("channels", self.channels), ("units", self.units), ("kinds", self.kinds)):
            if len(v) != c:
                raise ValueError(f"{name} has {len(v)} entries for {c} channels")
        self.channels, self.units, self.kinds = list(self.channels), list(self.units), list(self.kinds)
        if self.rate is None and self.timestamps is None:
            raise ValueError("a recording needs a sample rate or timestamps")
        if self.rate is not None and not self.rate > 0:
            raise ValueError(f"rate must be > 0 Hz, got {self.rate}")
        if self.timestamps is not None:
            self.timestamps = np.asarray(self.timestamps, dtype=np.float64)
            if self.timestamps.shape != (n,):
                raise ValueError(f"timestamps must have shape ({n},), got {self.timestamps.shape}")
            if n > 1 and not (np.diff(self.timestamps) >= 0).all():
                raise ValueError("timestamps must not decrease")
        if self.labels is not None:
            self.labels = np.asarray(self.labels).astype(np.int64)
            if self.labels.shape != (n,):
                raise ValueError(f"labels must have shape ({n},), got {self.labels.shape}")
        for k, v in self.extras.items():
            if len(v) != n:
                raise ValueError(f"extra {k!r} has {len(v)} samples, expected {n}")

    # ------------------------------------------------------------------ basics
    @property
    def n_samples(self) -> int:
        return self.data.shape[0]

    @property
    def times(self) -> np.ndarray:
        """Time of each sample in s (the timestamps, or sample number / rate)."""
        if self.timestamps is not None:
            return self.timestamps
        return np.arange(self.n_samples) / self.rate

    @property
    def duration(self) -> float:
        """Length in s."""
        t = self.times
        return float(t[-1] - t[0]) + (1.0 / self.rate if self.rate else 0.0) if len(t) else 0.0

    def index(self, name: str) -> int:
        try:
            return self.channels.index(name)
        except ValueError:
            raise KeyError(f"no channel {name!r}; channels are {self.channels}") from None

    def channel(self, name: str) -> np.ndarray:
        """One channel's samples."""
        return self.data[:, self.index(name)]

    def of_kind(self, kind: str) -> Recording:
        """The channels of one kind (e.g. "emg") as a recording."""
        cols = [i for i, k in enumerate(self.kinds) if k == kind]
        if not cols:
            raise KeyError(f"no {kind!r} channels; kinds are {sorted(set(self.kinds))}")
        return self.select([self.channels[i] for i in cols])

    @property
    def emg(self) -> np.ndarray:
        """The EMG channels' samples, (n_samples, n_emg)."""
        return self.data[:, [i for i, k in enumerate(self.kinds) if k == "emg"]]

    def select(self, names: Sequence[str]) -> Recording:
        cols = [self.index(n) for n in names]
        return Recording(
            self.data[:, cols],
            [self.channels[i] for i in cols],
            [self.units[i] for i in cols],
            [self.kinds[i] for i in cols],
            self.rate,
            self.timestamps,
            self.labels,
            dict(self.extras),
            dict(self.metadata),
        )

    def slice(self, start: float = 0.0, stop: float | None = None) -> Recording:
        """Samples with start <= time < stop (seconds)."""
        t = self.times
        keep = (t >= start) & (t < (np.inf if stop is None else stop))
        return self._rows(keep)

    def _rows(self, keep: np.ndarray) -> Recording:
        ts = None
        if self.timestamps is not None:
            ts = self.timestamps[keep]
            ts = ts - ts[0] if len(ts) else ts
        return Recording(
            self.data[keep],
            self.channels,
            self.units,
            self.kinds,
            self.rate,
            ts,
            None if self.labels is None else self.labels[keep],
            {k: np.asarray(v)[keep] for k, v in self.extras.items()},
            dict(self.metadata),
        )

    def resample(self, rate: float) -> Recording:
        """The recording on a regular grid at ``rate`` Hz.

        Channels are interpolated linearly; labels and extras are held (the
        last sample at or before each new time), so classes are never blended.
        """
        if not rate > 0:
            raise ValueError(f"rate must be > 0 Hz, got {rate}")
        t = self.times
        if len(t) == 0:
            raise ValueError("cannot resample an empty recording")
        new_t = t[0] + np.arange(int(np.floor((t[-1] - t[0]) * rate)) + 1) / rate
        data = np.stack([np.interp(new_t, t, self.data[:, j]) for j in range(self.data.shape[1])], axis=1)
        hold = np.clip(np.searchsorted(t, new_t, side="right") - 1, 0, len(t) - 1)
        meta = dict(self.metadata)
        meta["resampled_from"] = self.rate if self.timestamps is None else "timestamps"
        return Recording(
            data,
            self.channels,
            self.units,
            self.kinds,
            float(rate),
            None,
            None if self.labels is None else self.labels[hold],
            {k: np.asarray(v)[hold] for k, v in self.extras.items()},
            meta,
        )

    @staticmethod
    def concatenate(parts: Sequence[Recording]) -> Recording:
        """Recordings with the same channels and rate, one after the other."""
        if not parts:
            raise ValueError("nothing to concatenate")
        first = parts[0]
        for p in parts[1:]:
            if p.channels != first.channels or p.rate != first.rate:
                raise ValueError("recordings to concatenate must have the same channels and rate")
        labels = None if any(p.labels is None for p in parts) else np.concatenate([p.labels for p in parts])
        extras = {
            k: np.concatenate([np.asarray(p.extras[k]) for p in parts])
            for k in first.extras
            if all(k in p.extras for p in parts)
        }
        ts = None
        if all(p.timestamps is not None for p in parts):
            off, chunks = 0.0, []
            for p in parts:
                chunks.append(p.timestamps - p.timestamps[0] + off)
                off = chunks[-1][-1] + (1.0 / first.rate if first.rate else 0.0)
            ts = np.concatenate(chunks)
        meta = dict(first.metadata)
        meta["parts"] = [p.metadata.get("file") for p in parts]
        return Recording(
            np.concatenate([p.data for p in parts]),
            first.channels,
            first.units,
            first.kinds,
            first.rate,
            ts,
            labels,
            extras,
            meta,
        )
