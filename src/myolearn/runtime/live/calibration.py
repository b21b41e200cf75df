"""EMG calibration as the first phase of a live session: rest, then a maximal contraction of each channel.

While it runs the arm is held (zero velocity), the controller waits, and
the subject is cued: "rest" for ``rest_s`` seconds, then "contract <channel>
as hard as you can" for ``contraction_s`` seconds per channel. The smoothed
channels of the source's :class:`~myolearn.signals.pipeline.EMGPipeline`
are collected per phase; at the end :func:`~myolearn.signals.pipeline.calibrate`
maps each channel's rest level to 0 and its maximal contraction to 1, and
the pipeline uses that from then on. A calibration is saved as JSON under a
name (``<folder>/<name>.json``) and can be reused by name instead of
calibrating again; the session's recording keeps it either way.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ...signals import Calibration
from ...signals.pipeline import calibrate

__all__ = ["CalibrationPhase", "save_calibration", "load_calibration"]


def save_calibration(
    path: str | os.PathLike, cal: Calibration, channels: Sequence[str], extra: Mapping[str, Any] | None = None
) -> Path:
    """Write a calibration (rest and maximum per channel) as JSON, atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    doc = {
        "format": "myolearn-calibration",
        "version": 1,
        "channels": list(channels),
        "rest": cal.low.tolist(),
        "max": cal.high.tolist(),
        **dict(extra or {}),
    }
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(doc, indent=2))
    os.replace(tmp, path)
    return path


def load_calibration(path: str | os.PathLike, n_channels: int | None = None) -> Calibration:
    """Read a calibration written by :func:`save_calibration` (ValueError naming the file if it is wrong)."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
        low, high = np.asarray(doc["rest"], dtype=np.float64), np.asarray(doc["max"], dtype=np.float64)
    except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
        raise ValueError(f"calibration {path}: unreadable ({e})") from e
    if doc.get("format") != "myolearn-calibration":
        raise ValueError(f"calibration {path}: not a myolearn calibration")
    if low.shape != high.shape or low.ndim != 1 or not (np.isfinite(low).all() and np.isfinite(high).all()):
        raise ValueError(f"calibration {path}: rest and max must be finite, one value per channel")
    if not (high > low).all():
        raise ValueError(f"calibration {path}: channel(s) {np.flatnonzero(high <= low).tolist()} have max <= rest")
    if n_channels is not None and low.size != n_channels:
        raise ValueError(f"calibration {path} is for {low.size} channels, the source has {n_channels}")
    cal = Calibration(low.size)
    cal.low, cal.high = low, high
    return cal


class CalibrationPhase:
    """The calibration phase (see the module docstring) for a source with an EMG ``pipeline``."""

    def __init__(
        self,
        pipeline,
        channels: Sequence[str],
        rest_s: float = 5.0,
        contraction_s: float = 3.0,
        save: str | os.PathLike | None = None,
    ) -> None:
        self.pipeline, self.channels = pipeline, list(channels)
        if len(self.channels) != pipeline.n_channels:
            raise ValueError(f"{len(self.channels)} channel names for {pipeline.n_channels} channels")
        self.rest_s, self.contraction_s = float(rest_s), float(contraction_s)
        self.save_path = None if save is None else Path(save)
        self.duration = self.rest_s + len(self.channels) * self.contraction_s
        self.done = False
        self.result: Calibration | None = None
        self._rest: list[np.ndarray] = []
        self._max: dict[int, list[np.ndarray]] = {c: [] for c in range(len(self.channels))}
        self._cue: str | None = None
        pipeline.calibration = None  # the raw smoothed channels while calibrating

    def phase(self, t: float) -> tuple[str, int | None, float]:
        """(what to do, channel or None, when the phase ends) at session time ``t``."""
        if t < self.rest_s:
            return "rest", None, self.rest_s
        c = int((t - self.rest_s) // self.contraction_s)
        return f"contract {self.channels[c]} as hard as you can", c, self.rest_s + (c + 1) * self.contraction_s

    def step(self, t: float, channels: np.ndarray) -> str | None:
        """Collect this step's smoothed channels; returns the cue text when it changes (else None).
        After the last phase the calibration is computed, applied and saved; :attr:`done` is then True."""
        if t >= self.duration:
            self._finish()
            return "calibrated"
        text, c, _ = self.phase(t)
        (self._rest if c is None else self._max[c]).append(np.array(channels, dtype=np.float64))
        if text != self._cue:
            self._cue = text
            return text
        return None

    def cue(self, t: float) -> dict[str, Any]:
        text, c, end = self.phase(min(t, self.duration - 1e-9))
        nxt = self.phase(end)[0] if end < self.duration else "start"
        return {"now": f"calibration: {text}", "next": nxt, "next_at": end}

    def _finish(self) -> None:
        if not self._rest or any(not v for v in self._max.values()):
            raise RuntimeError("the calibration phases were too short to record every channel at this rate")
        cal = calibrate(np.array(self._rest), {c: np.array(v) for c, v in self._max.items()})
        self.pipeline.calibration = cal
        self.result = cal
        self.done = True
        if self.save_path is not None:
            save_calibration(
                self.save_path, cal, self.channels, {"rest_s": self.rest_s, "contraction_s": self.contraction_s}
            )

    def describe(self) -> dict[str, Any]:
        out: dict[str, Any] = {"channels": self.channels, "rest_s": self.rest_s, "contraction_s": self.contraction_s}
        if self.result is not None:
            out.update({"rest": self.result.low.tolist(), "max": self.result.high.tolist()})
        return out
