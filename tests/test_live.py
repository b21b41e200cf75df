"""myolearn live: configuration errors name the key, safe stops, a Dynamixel arm, playback input."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
import warnings

import numpy as np
import pytest

from myolearn.experiments.live import ConfigError, load_config, run_live
from myolearn.io.bag import Playback
from myolearn.runtime import load_checkpoint


@pytest.mark.parametrize("cfg,key", [
    ({"rate": 5}, "'rate'"),
    ({"input": {"kind": "camera"}}, "'input.kind'"),
    ({"arm": {"kind": "dynamixel", "port": "/dev/null", "protocol": 3, "ids": [1, 2]}}, "'arm.protocol'"),
    ({"arm": {"kind": "dynamixel", "protocol": 1, "ids": [1, 2]}}, "'arm.port' is missing"),
    ({"learner": {"learn": "yes"}}, "'learner.learn' must be bool"),
    ({"duration": True}, "'duration' must be int or float"),
    ({"speed": 1}, "unknown config key"),
    ({"realtime": 1}, "'realtime' must be bool"),
    ({"cpu": 4096}, "'cpu' must be one of the CPUs"),
    ({"spin": "yes"}, "'spin' must be bool or int or float"),
    ({"spin": -0.001}, "'spin' must be true, false or seconds >= 0"),
    ({"realtime": True, "spin": True}, "'realtime' and 'spin'"),
    ({"input": {"kind": "lsl", "type": "EMG", "name": "x"}}, "exactly one of 'name' and 'type'"),
])
def test_config_errors_name_the_key(cfg, key):
    with pytest.raises(ConfigError, match=key):
        load_config(cfg)


def test_simulated_run_records_and_saves(tmp_path):
    # functional checks: a tolerant watchdog (its timing is tested on a simulated clock in test_loop)
    import os

    cfg = {"rate": 200, "duration": 1.0, "input": {"kind": "simulated", "seed": 2}, "watchdog_periods": 20,
           "record": str(tmp_path / "rec"), "save": str(tmp_path / "ac.npz"), "realtime": True,
           "cpu": max(os.sched_getaffinity(0))}  # the loop pinned, the writer on the other CPUs
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # SCHED_FIFO refused where unprivileged
        out = run_live(cfg, echo=lambda s: None)
    # a second at 200 Hz: every period is either stepped or, after a stall of the machine, skipped (missed)
    assert out["stopped_by"] is None and 199 <= out["steps"] + out["missed"] <= 200 and out["steps"] >= 100
    ac = load_checkpoint(tmp_path / "ac.npz")
    assert ac.steps >= out["steps"] - 1
    msgs = list(Playback(tmp_path / "rec"))
    topics = {m.topic for m in msgs}
    assert {"/emg", "/targets", "/arm/joint_states", "/command", "/reward", "/events"} <= topics
    cmds = [m.data for m in msgs if m.topic == "/command"]
    assert np.all(np.abs(np.array(cmds)) <= 1023) and np.array_equal(cmds[-1], [0.0, 0.0])
    # the recording drives the same loop as input; this loop busy-waits for its deadlines on its own CPU
    out2 = run_live({"rate": 200, "duration": 0.5, "input": {"kind": "playback", "path": str(tmp_path / "rec")},
                     "watchdog_periods": 20, "spin": True, "cpu": max(os.sched_getaffinity(0))},
                    echo=lambda s: None)
    assert out2["steps"] > 80 and out2["cpu_fraction"] > 0.3 > out["cpu_fraction"]  # about 1.0 and 0.1


def _writer_pids() -> list[int]:
    """This process's recorder writer processes (from /proc)."""
    import os
    from pathlib import Path

    pids = []
    for d in Path("/proc").iterdir():
        try:
            if d.name.isdigit() and b"_writer_main" in (d / "cmdline").read_bytes():
                if int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) == os.getpid():
                    pids.append(int(d.name))
        except OSError:
            continue
    return pids


def test_a_failed_recorder_stops_the_run_and_the_checkpoint_is_still_saved(tmp_path):
    import os
    import threading

    def kill_writer():
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            pids = _writer_pids()
            if pids and (tmp_path / "rec" / "segment_00001").exists():  # the loop has run for a second
                for pid in pids:
                    os.kill(pid, signal.SIGKILL)
                return
            time.sleep(0.05)

    killer = threading.Thread(target=kill_writer, daemon=True)
    killer.start()
    cfg = {"rate": 200, "duration": 10.0, "input": {"kind": "simulated"}, "watchdog_periods": 20,
           "record": str(tmp_path / "rec"), "save": str(tmp_path / "ac.npz")}
    t0 = time.monotonic()
    with pytest.raises(RuntimeError, match="writer process"):
        run_live(cfg, echo=lambda s: None)
    assert time.monotonic() - t0 < 9.0  # stopped at the failure, not at the end
    killer.join()
    assert load_checkpoint(tmp_path / "ac.npz").steps > 10
    assert sum(1 for _ in Playback(tmp_path / "rec")) > 0  # the closed segments


@pytest.mark.slow
def test_sigterm_stops_safely(tmp_path):
    cfg = tmp_path / "c.json"
    cfg.write_text(json.dumps({"rate": 200, "input": {"kind": "simulated"}, "record": str(tmp_path / "rec"),
                               "save": str(tmp_path / "ac.npz"), "watchdog_periods": 20}))
    p = subprocess.Popen([sys.executable, "-m", "myolearn.cli", "live", "--config", str(cfg)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # Stop it once the loop has run for a recorded second (the second segment opened), however long the start
    # (imports, numba compilation) took on this machine: a fixed sleep raced the start on a slow CI host.
    deadline = time.monotonic() + 60
    while not (tmp_path / "rec" / "segment_00001").exists():
        assert p.poll() is None, p.communicate()[1]
        assert time.monotonic() < deadline, "the live run did not record a second within 60 s"
        time.sleep(0.05)
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=30)
    assert p.returncode == 0, err
    assert json.loads(out)["stopped_by"] == "stop"
    assert load_checkpoint(tmp_path / "ac.npz").steps > 100
    pb = Playback(tmp_path / "rec")
    msgs = list(pb)
    assert not pb.skipped  # the recording was closed
    assert [m.data for m in msgs if m.kind == "event"][-1] == "stopped"
    assert np.array_equal([m.data for m in msgs if m.topic == "/command"][-1], [0.0, 0.0])


def test_dynamixel_arm_through_the_sdk(tmp_path):
    pytest.importorskip("dynamixel_sdk")
    from myolearn.arms.virtual_dynamixel import VirtualDynamixelBus

    with VirtualDynamixelBus(1, ids=[2, 4], positions=[512, 512], limits=[(200, 800), (200, 800)]) as vb:
        cfg = {"rate": 50, "duration": 1.0, "input": {"kind": "simulated"},
               "arm": {"kind": "dynamixel", "port": vb.port, "protocol": 1, "ids": [2, 4],
                       "limits": [[300, 700], [300, 700]]}, "watchdog_periods": 20}
        out = run_live(cfg, echo=lambda s: None)
        assert out["steps"] >= 40
        assert vb.packets > 4 * out["steps"]  # real SDK packets every step
        assert vb.value(2, "torque") == 0 and vb.value(4, "torque") == 0  # torque off at the end
        assert 300 <= vb.value(2, "present_position") <= 700


def test_commands_published_on_lsl():
    pylsl = pytest.importorskip("pylsl")
    import threading
    import uuid

    name = f"myolearn-{uuid.uuid4().hex[:8]}"
    got: list = []

    def listen():
        res = pylsl.resolve_byprop("name", name, timeout=10.0)
        inlet = pylsl.StreamInlet(res[0])
        t0 = time.time()
        while time.time() - t0 < 6 and len(got) < 50:
            chunk, _ = inlet.pull_chunk(timeout=0.2)
            got.extend(chunk)

    th = threading.Thread(target=listen)
    th.start()
    run_live({"rate": 100, "duration": 3.0, "input": {"kind": "simulated"}, "publish": name, "watchdog_periods": 20},
             echo=lambda s: None)
    th.join()
    a = np.array(got)
    assert len(a) >= 50 and a.shape[1] == 3
    assert np.all(np.abs(a[:, :2]) <= 1023) and set(np.unique(a[:, 2])) <= {0.0, 1.0, -0.5}
