"""A live configuration at its edges: every bound's edge value, and what each validator must let through.

``test_live_config.py`` gives every field a bad value well past its bound;
the mutants of ``make mutate ONLY=config`` (docs/mutation.md) that it let
through move a bound onto its edge (``gt`` <-> ``ge``: 0 accepted, or 1000
refused) or turn a validator's comparison round so that a good value is
refused. So here: each bound's edge value itself, accepted or refused as the
model's documentation says, and for each validator the good values next to
the bad one.
"""

from __future__ import annotations

import json
import os

import pytest

from myolearn.config import ConfigError
from myolearn.live.assembly import load_live_config

DXL = {"kind": "dynamixel", "profile": "smart_arm", "port": "/dev/ttyUSB0"}
LSL = {"kind": "lsl", "type": "EMG"}
HUMAN = {"preset": "pilarski2011/human"}
CPU = min(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 0

# (configuration, the key named in the error, or None: accepted)
EDGES = [
    ({"duration": 0.0}, "duration"),  # gt 0
    ({"duration": 1e-9}, None),
    ({"rate": 30}, None),  # ge 30
    ({"rate": 1000}, None),  # le 1000
    ({"input": {"seed": 0}}, None),  # ge 0
    ({"input": {"minutes": 120.0}}, None),  # le 120
    ({"rate": 30, "input": {"speed": 100.0}}, None),  # le 100 (30 x 100 steps/s: under the loop's 10,000)
    ({"input": {**LSL, "name": None, "type": "x"}}, None),  # a one-character name
    ({"input": {**LSL, "emg": {"tau": 1.0}}}, None),  # le 1
    ({"camera": {"device": 0}}, None),  # ge 0
    ({"arm": {**DXL, "timeout_ms": 1000.0}}, None),  # le 1000
    ({"arm": {**DXL, "retries": 0}}, None),  # ge 0
    ({"arm": {**DXL, "retries": 10}}, None),  # le 10
    ({"arm": {**DXL, "watchdog_ms": 20}}, None),  # ge 20
    ({"arm": {**DXL, "watchdog_ms": 2540}}, None),  # le 2540
    ({"arm": {**DXL, "heartbeat_timeout_s": 0.1}}, None),  # ge 0.1
    ({"arm": {**DXL, "heartbeat_timeout_s": 60.0}}, None),  # le 60
    ({**HUMAN, "reward": {"kind": "human", "reward_trace_decay": 0.0}}, None),  # ge 0
    ({**HUMAN, "reward": {"kind": "human", "threshold": 0.0}}, None),  # ge 0
    ({"task": {"interval": [0.0, 5.0]}}, "task.interval"),  # each end gt 0
    ({"console": {"port": 65535}}, None),  # le 65535
    ({"console": {"token": "a" * 7}}, "console.token"),  # at least 8
    ({"console": {"token": "a" * 8}}, None),
    ({"console": {"token": "a" * 256}}, None),  # at most 256
    ({"console": {"token": "a" * 257}}, "console.token"),
    ({"loop": {"spin": 0.0}}, None),  # ge 0
    # rate x speed: at most 10,000 steps/s (100 x 100 is the edge); 'realtime' needs spin < one period
    ({"rate": 100, "input": {"speed": 100.0}}, None),
    ({"rate": 101, "input": {"speed": 99.01}}, "loop"),
    ({"rate": 200, "loop": {"realtime": True, "spin": 0.005}}, "loop"),  # spin = the period (1 / 200 s)
    ({"rate": 200, "loop": {"realtime": True, "spin": 0.004}}, None),
]


@pytest.mark.parametrize("cfg,key", EDGES, ids=[json.dumps(c) for c, _ in EDGES])
def test_each_bound_at_its_edge(cfg, key):
    if key is None:
        load_live_config(cfg)
    else:
        with pytest.raises(ConfigError, match=f"config key '{key}'"):
            load_live_config(cfg)


GOOD = [
    {"input": {**LSL, "emg": {"pairs": [[0, 1]]}}},  # channel 0 is a channel
    {"input": {**LSL, "emg": {"pairs": [[1, 0], [2, 3]]}}},
    {"input": {**LSL, "emg": {"pairs": [[0, 1], [2, 3]], "scale": [0.5, 2.0]}}},  # a divisor per pair
    {"input": {**LSL, "emg": {"scale": [0.5]}}},  # the preset's pairs: checked when the session is built
    {"input": {"kind": "lsl", "name": "Myo"}},  # exactly one of name and type
    {"camera": {"path": "."}},  # a recorded session (a folder), no device
    {"arm": {**DXL, "joints": {"elbow": 0, "hand": 252}}},  # the ids' range, both ends
    {"arm": {**DXL, "limits": {"elbow": [0, 1]}}},  # 0 <= low < high
    {**HUMAN, "reward": {"kind": "human", "markers": {}}},  # type "Markers" by default
    {**HUMAN, "reward": {"kind": "human", "markers": {"name": "box", "type": None}}},
    {"task": {"interval": 5.0}},
    {"task": {"interval": [5.0, 5.0]}},  # low <= high
    {"loop": {"cpu": CPU}},
    {"loop": {"cpu": None}},
    {"input": {**LSL}, "calibration": {"name": "alice"}},
    {"input": {"kind": "playback", "path": ".", "emg": {}}, "calibration": {}},  # raw EMG from a recording
    {"arm": DXL},  # a real arm at the input's speed 1
    {"input": {"speed": 10.0}},  # a simulated arm runs at any speed
    {"preset": "pilarski2013/w-predictive-acrl", "reward": {"kind": "error"}},
    {"input": {"speed": 2.0}},  # an input without a kind: the simulated subject
]


@pytest.mark.parametrize("cfg", GOOD, ids=[json.dumps(c) for c in GOOD])
def test_good_values_next_to_each_check_pass(cfg):
    load_live_config(cfg)


BAD = [
    ({"input": {**LSL, "emg": {"pairs": [[0, 1], [2, 3]], "scale": [1.0]}}}, "input.emg", "1 values for 2 pairs"),
    ({"input": {"kind": "lsl", "name": "Myo", "type": "EMG"}}, "input", "exactly one of 'name' and 'type'"),
    ({"camera": {"path": "/no/video.avi"}}, "camera", "no video file or recording at /no/video.avi"),
    ({"camera": {}}, "camera", "exactly one of 'device' and 'path'"),
    ({"arm": {**DXL, "joints": {}}}, "arm.joints", "needs at least one joint"),
    ({"arm": {**DXL, "limits": {"elbow": [500, 500]}}}, "arm.limits", "0 <= low < high"),
    ({**HUMAN, "reward": {"kind": "human", "markers": {"type": None}}}, "reward.markers", "give 'name' or 'type'"),
    ({"input": LSL, "calibration": {"name": "a", "use": "b"}}, "calibration", "not both"),
    ({"arm": {**DXL}, "input": {"speed": 2.0}}, "arm", "runs in real time"),
    # slower than real time is not real time either (a rule of "speed > 1" would let these through)
    ({"arm": {**DXL}, "input": {"speed": 0.5}}, "arm", "runs in real time"),
    ({"arm": {**DXL}, "input": {"kind": "simulated", "speed": 0.999}}, "arm", "runs in real time"),
]


@pytest.mark.parametrize("cfg,key,fragment", BAD, ids=[json.dumps(c) for c, _, _ in BAD])
def test_bad_values_next_to_the_good_ones_fail(cfg, key, fragment):
    with pytest.raises(ConfigError) as e:
        load_live_config(cfg)
    assert f"config key '{key}'" in str(e.value) and fragment in str(e.value), str(e.value)


def test_files_that_must_exist_or_must_not(tmp_path):
    (tmp_path / "alice.json").write_text("{}")
    c = load_live_config({"input": LSL, "calibration": {"use": "alice", "folder": str(tmp_path)}})
    assert c.calibration.use == "alice"
    ckpt = tmp_path / "ac.npz"
    ckpt.write_bytes(b"checked against the preset when the session is built")
    assert str(load_live_config({"controller": {"checkpoint": str(ckpt)}}).controller.checkpoint) == str(ckpt)
    assert load_live_config({"record": {"path": str(tmp_path / "new")}}).record.path == tmp_path / "new"
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "session.json").write_text("{}")
    with pytest.raises(ConfigError, match="config key 'record.path'.*already holds a recording session"):
        load_live_config({"record": {"path": str(tmp_path / "old")}})


@pytest.mark.parametrize("spin,seconds", [(True, float("inf")), (False, 0.0), (0.002, 0.002)])
def test_spin_in_seconds(spin, seconds):
    assert load_live_config({"loop": {"spin": spin}}).loop.spin_seconds == seconds
