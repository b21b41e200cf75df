"""Lab Streaming Layer: EMG in from any LSL stream (the Myo, Delsys and OpenBCI
bridges publish LSL), predictions and commands out.

:class:`LSLInput` finds a stream by name or type, and keeps receiving after
the stream drops and comes back (an outlet with the same source id: LSL's
inlet recovery). Non-finite samples are replaced by the channel's last good
value and counted (:attr:`LSLInput.bad_samples`); :meth:`LSLInput.age` is the
time since the last sample, for a watchdog. :class:`LSLOutput` publishes a
labelled stream.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["LSLInput", "LSLOutput"]


def _pylsl():
    import pylsl

    return pylsl


class LSLInput:
    """Samples from an LSL stream, found by ``name`` or ``type`` (e.g. "EMG").

    Parameters
    ----------
    name, type : what to look for (give one).
    timeout : seconds to wait for the stream to appear (TimeoutError after).
    """

    def __init__(self, name: str | None = None, type: str | None = None, timeout: float = 5.0) -> None:
        if (name is None) == (type is None):
            raise ValueError("give exactly one of name and type")
        pylsl = _pylsl()
        prop, value = ("name", name) if name is not None else ("type", type)
        found = pylsl.resolve_byprop(prop, value, timeout=timeout)
        if not found:
            raise TimeoutError(f"no LSL stream with {prop}={value!r} found within {timeout} s")
        self.info = found[0]
        self.inlet = pylsl.StreamInlet(self.info, max_buflen=10, recover=True)
        self.inlet.open_stream(timeout=timeout)
        self.n_channels = self.info.channel_count()
        self.rate = self.info.nominal_srate()
        self.name, self.type, self.source_id = self.info.name(), self.info.type(), self.info.source_id()
        self.labels = self._labels()
        self._last = np.zeros(self.n_channels)
        self._last_arrival: float | None = None
        self.bad_samples = 0
        self.received = 0

    def _labels(self) -> list[str]:
        try:
            full = self.inlet.info(timeout=2.0)
            ch = full.desc().child("channels").child("channel")
            labels = []
            for _ in range(self.n_channels):
                labels.append(ch.child_value("label"))
                ch = ch.next_sibling()
            if all(labels):
                return labels
        except Exception:  # pragma: no cover - streams without a description
            pass
        return [f"ch{i + 1}" for i in range(self.n_channels)]

    def pull(self, timeout: float = 0.0, max_samples: int = 4096) -> tuple[np.ndarray, np.ndarray]:
        """Everything that arrived (up to ``max_samples``): samples (n, channels) and LSL timestamps (n,) in s."""
        data, ts = self.inlet.pull_chunk(timeout=timeout, max_samples=max_samples)
        if not ts:
            return np.empty((0, self.n_channels)), np.empty(0)
        x = np.asarray(data, dtype=np.float64).reshape(len(ts), self.n_channels)
        bad = ~np.isfinite(x)
        if bad.any():
            self.bad_samples += int(bad.any(axis=1).sum())
            for i in range(len(x)):  # hold each channel's last good value
                row = x[i]
                m = ~np.isfinite(row)
                row[m] = self._last[m]
                self._last = row.copy()
        self._last = x[-1].copy()
        self.received += len(ts)
        self._last_arrival = _pylsl().local_clock()
        return x, np.asarray(ts)

    def age(self) -> float:
        """Seconds since the last sample arrived (inf before the first)."""
        if self._last_arrival is None:
            return float("inf")
        return _pylsl().local_clock() - self._last_arrival

    def close(self) -> None:
        self.inlet.close_stream()


class LSLOutput:
    """Publish a labelled stream (predictions, commands) on LSL."""

    def __init__(
        self, name: str, type: str, labels: Sequence[str], rate: float = 0.0, source_id: str | None = None
    ) -> None:
        pylsl = _pylsl()
        info = pylsl.StreamInfo(
            name, type, len(labels), float(rate), pylsl.cf_double64, source_id or f"myolearn-{name}"
        )
        chans = info.desc().append_child("channels")
        for lab in labels:
            chans.append_child("channel").append_child_value("label", str(lab))
        self.labels = list(labels)
        self.outlet = pylsl.StreamOutlet(info)

    def push(self, values, timestamp: float | None = None) -> None:
        v = np.asarray(values, dtype=np.float64).ravel()
        if v.shape != (len(self.labels),):
            raise ValueError(f"expected {len(self.labels)} values ({', '.join(self.labels)}), got {v.shape}")
        if not np.isfinite(v).all():
            raise ValueError("LSL output values must be finite")
        if timestamp is None:
            self.outlet.push_sample(v.tolist())
        else:
            self.outlet.push_sample(v.tolist(), timestamp)
