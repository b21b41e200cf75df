"""LSL on loopback with real outlets (pylsl ships liblsl)."""

from __future__ import annotations

import time
import uuid

import numpy as np
import pytest

pylsl = pytest.importorskip("pylsl")

from myolearn.io.lsl import LSLInput, LSLOutput  # noqa: E402


def _outlet(name, source, n=4, labels=None):
    info = pylsl.StreamInfo(name, "EMG", n, 200.0, pylsl.cf_float32, source)
    if labels:
        ch = info.desc().append_child("channels")
        for lab in labels:
            ch.append_child("channel").append_child_value("label", lab)
    return pylsl.StreamOutlet(info)


def _collect(inp, n, seconds=5.0):
    got, t0 = [], time.time()
    while len(got) < n and time.time() - t0 < seconds:
        x, _ = inp.pull(timeout=0.2)
        got.extend(x.tolist())
    return np.array(got)


def test_reads_a_real_outlet_and_reconnects():
    name, src = f"EMG-{uuid.uuid4().hex[:8]}", f"src-{uuid.uuid4().hex[:8]}"
    out = _outlet(name, src, labels=["BI", "TRI", "WF", "WE"])
    inp = LSLInput(name=name, timeout=5.0)
    assert inp.n_channels == 4 and inp.rate == 200.0 and inp.labels == ["BI", "TRI", "WF", "WE"]
    assert out.wait_for_consumers(20.0)  # the inlet's data connection is up: nothing pushed from here is lost
    for k in range(40):
        out.push_sample([k, k + 1, k + 2, k + 3])
    x = _collect(inp, 40)
    assert np.array_equal(x[:, 0], np.arange(40)) and np.array_equal(x[:, 3], np.arange(3, 43))
    assert inp.age() < 5.0
    del out  # the stream drops ...
    t0 = time.time()  # ... which a resolver sees (an event, not a fixed wait)
    gone = False
    while not gone and time.time() - t0 < 20.0:
        gone = not pylsl.resolve_byprop("source_id", src, timeout=0.5)
    assert gone, "the dropped stream is still resolved after 20 s"
    out2 = _outlet(name, src)  # ... and comes back with the same source id
    # Samples pushed before the inlet has found the new outlet are not delivered, and how long recovery
    # takes depends on the machine, so push until they arrive (up to 20 s) rather than after a fixed wait.
    got, k, t0 = [], 100, time.time()
    while len(got) < 30 and time.time() - t0 < 20.0:
        out2.push_sample([k] * 4)
        k += 1
        x, _ = inp.pull(timeout=0.01)
        got.extend(x.tolist())
    y = np.array(got)
    assert len(y) >= 30, f"{len(y)} samples within 20 s of the stream coming back"
    assert y[0, 0] >= 100 and np.array_equal(y[:, 0], y[0, 0] + np.arange(len(y)))  # only new, none lost
    inp.close()


def test_non_finite_samples_are_held_and_counted():
    name = f"EMG-{uuid.uuid4().hex[:8]}"
    out = _outlet(name, name, n=2)
    inp = LSLInput(name=name)
    assert out.wait_for_consumers(20.0)
    for row in ([1.0, 2.0], [np.nan, 3.0], [4.0, np.inf]):
        out.push_sample(row)
    x = _collect(inp, 3)
    assert np.array_equal(x, [[1, 2], [1, 3], [4, 3]]) and inp.bad_samples == 2


def test_output_stream_and_errors():
    name = f"pred-{uuid.uuid4().hex[:8]}"
    out = LSLOutput(name, "Predictions", ["P_wrist", "P_hand"], rate=30.0)
    res = pylsl.resolve_byprop("name", name, timeout=5.0)
    inlet = pylsl.StreamInlet(res[0])
    inlet.open_stream(timeout=5.0)
    assert out.outlet.wait_for_consumers(20.0)
    out.push([0.5, -0.25])
    sample, _ = inlet.pull_sample(timeout=5.0)
    assert sample == [0.5, -0.25]
    with pytest.raises(ValueError, match="P_wrist, P_hand"):
        out.push([1.0])
    with pytest.raises(TimeoutError, match="no LSL stream with type='NoSuchType'"):
        LSLInput(type="NoSuchType", timeout=0.5)
