"""The live arms: the simulated models and real arms on a (virtual) Dynamixel bus through the real SDK."""

from __future__ import annotations

import copy
import json
import math
import time

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from myolearn.arms.dynamixel import SDK_TIMEOUT_MS
from myolearn.arms.profiles import BENTO_ARM, SMART_ARM
from myolearn.arms.virtual_dynamixel import ManualClock, VirtualDynamixelBus
from myolearn.runtime.live.arms import DynamixelArm, DynamixelError, SimulatedArm
from myolearn.runtime.live.base import Arm, ArmState, Hook
from test_dynamixel import record_waits, settled_requests

AX12_UNIT = 0.111 * 2 * math.pi / 60  # 0.011624 rad/s


def test_units_by_hand():
    assert AX12_UNIT == pytest.approx(0.011624, abs=5e-7)
    smart = SimulatedArm("smart_arm", 0.005)
    assert smart.from_native(np.ones(5)) == pytest.approx(np.full(5, 0.011624), abs=5e-7)
    assert smart.to_native(np.full(5, 100 * 0.011624)).tolist() == [100] * 5
    bento = SimulatedArm("bento", 0.005)
    assert bento.from_native(np.ones(5))[0] == pytest.approx(0.114 * 2 * math.pi / 60)  # 0.011938 rad/s
    assert SimulatedArm("arm2013", 1 / 30).to_native(np.array([0.5, -0.25, 1.0])).tolist() == [0.5, -0.25, 1.0]
    # position counts: an AX-12 count is 300/1024 degrees about 512, an MX count 360/4096 degrees about 2048
    assert SMART_ARM.from_counts(512 + 1) == pytest.approx(math.radians(300 / 1024))
    assert SMART_ARM.from_counts(1023) - SMART_ARM.from_counts(0) == pytest.approx(math.radians(1023 * 300 / 1024))
    assert BENTO_ARM.from_counts(2048 + 1) == pytest.approx(math.radians(360 / 4096))
    assert BENTO_ARM.from_counts(3072) == pytest.approx(math.pi / 2) and BENTO_ARM.to_counts(-math.pi / 2) == 1024
    mx2 = DynamixelArm("bento", "/dev/null", protocol=2.0)
    assert mx2.native_unit == "mx2" and mx2.from_native(np.ones(5))[0] == pytest.approx(0.229 * 2 * math.pi / 60)


def test_simulated_commands_in_either_unit():
    arm = SimulatedArm("smart_arm", 0.005)
    assert isinstance(arm, Arm) and arm.native_unit == "ax12"
    assert arm.command([2000, -2000, 1.4, 1.6, 0], "ax12").tolist() == [1023, -1023, 1, 2, 0]
    assert arm.command(np.array([10, -3, 0, 0, 0]) * AX12_UNIT).tolist() == [10, -3, 0, 0, 0]
    # one command is one dt: from rest, the 20 ms lag gives v = u (1 - exp(-dt/tau)), moved v dt
    fresh = SimulatedArm("smart_arm", 0.005)
    fresh.command([100, 0, 0, 0, 0], "ax12")
    v = 100 * AX12_UNIT * (1 - math.exp(-0.005 / 0.02))
    state = fresh.read()
    assert isinstance(state, ArmState)
    assert state.velocity[0] == pytest.approx(v) and state.position[0] == pytest.approx(v * 0.005)
    assert SimulatedArm("bento", 0.005).command(np.full(5, 100.0)).tolist() == [300] * 5  # cropped to the cap
    wrist = SimulatedArm("arm2013", 1 / 30)
    assert wrist.native_unit == "rad/s" and wrist.command([0.5, 0.0, -1.0]).tolist() == [0.5, 0.0, -1.0]
    with pytest.raises(ValueError, match="'rad/s' or 'ax12'"):
        arm.command(np.zeros(5), "rpm")
    with pytest.raises(ValueError, match="joint 'hand' is not finite"):
        arm.command([0, 0, 0, 0, np.nan])
    with pytest.raises(ValueError, match="one value per joint"):
        arm.command([0, 0])
    with pytest.raises(ValueError, match="unknown arm model 'smartarm'"):
        SimulatedArm("smartarm", 0.005)


big = st.floats(-1e6, 1e6)


@given(
    st.sampled_from(["smart_arm", "arm2013", "bento"]),
    st.booleans(),
    st.lists(st.lists(big, min_size=5, max_size=5), min_size=1, max_size=150),
)
def test_no_command_stream_drives_a_simulated_joint_past_its_limits(model, native, stream):
    arm = SimulatedArm(model, 0.01)
    n, lim = len(arm.joints), arm.limits
    for c in stream:
        arm.command(np.array(c[:n]), arm.native_unit if native else "rad/s")
        p = arm.read().position
        assert (p >= lim[:, 0]).all() and (p <= lim[:, 1]).all()
    stopped = copy.deepcopy(arm.sim)
    stopped.command(np.zeros(n))  # what the simulated arm is after one step of zero velocity
    arm.close()
    state = arm.read()  # the arm itself, not the command it says it sent
    assert np.array_equal(state.position, stopped.position) and np.array_equal(state.velocity, stopped.velocity)


def test_streams_and_description():
    arm = SimulatedArm("bento", 0.005)
    js, cmd = arm.streams
    assert (js.name, js.kind, js.labels, js.units) == ("joint_states", "joint_state", arm.joints, ("rad",) * 5)
    assert (cmd.name, cmd.kind, cmd.units) == ("command", "array", ("mx",) * 5)
    assert set(arm.topics()) == {"/arm/joint_states", "/arm/command"}
    d = json.loads(json.dumps(arm.describe()))
    assert d["model"] == "bento" and d["joints"] == list(BENTO_ARM.joints) and d["native_unit"] == "mx"
    assert np.allclose(d["limits"], BENTO_ARM.limits_rad()) and d["kinematics"][-1]["name"] == "tip"


def test_smart_arm_subset_on_a_protocol_1_bus():
    clock = ManualClock()
    with VirtualDynamixelBus(1, ids=[2, 4], positions=[512 + 100, 512], clock=clock) as vb:  # servo limits 0..1023
        with DynamixelArm("smart_arm", vb.port, joints={"elbow": 2, "wrist_flexion": 4}, timeout_ms=200) as arm:
            assert arm.joints == ("elbow", "wrist_flexion") and arm.native_unit == "ax12"
            s = arm.read()
            assert s.position == pytest.approx([math.radians(100 * 300 / 1024), 0.0]) and (s.velocity == 0).all()
            assert arm.command([100.0, -100.0]).tolist() == [1023, -1023]  # rad/s, cropped
            assert vb.value(2, "goal_position") == 853 and vb.value(4, "goal_position") == 171  # +-100 degrees
            clock.advance(0.1)  # 1023 units = 11.89 rad/s: 0.1 s is 232.6 counts
            s = arm.read()
            assert s.position[1] == pytest.approx(
                (512 - round(1023 * AX12_UNIT * 0.1 / SMART_ARM.rad_per_count) - 512) * SMART_ARM.rad_per_count
            )
            assert s.velocity == pytest.approx([1023 * AX12_UNIT, -1023 * AX12_UNIT])
            clock.advance(1.0)
            assert arm.read().position == pytest.approx(SMART_ARM.from_counts([853, 171]))  # at the limits, no further
            assert arm.command([300, 0], "ax12").tolist() == [0, 0]  # at the limit: nothing further
            arm.stop()
            d = arm.describe()
            assert (d["port"], d["protocol"], d["ids"], d["joints"]) == (
                vb.port,
                1.0,
                [2, 4],
                ["elbow", "wrist_flexion"],
            )
            assert d["held_joints"] == {"shoulder_rotation": 0.0, "wrist_rotation": 0.0, "hand": 0.5}
            assert len(d["kinematics"]) == 6
        assert vb.value(2, "torque") == 0 and vb.value(4, "torque") == 0
        arm.close()  # idempotent


def test_bento_on_protocol_1_mx_servos():
    clock = ManualClock()
    with VirtualDynamixelBus(
        1, ids=[1, 2, 3, 4, 5], positions=[2048, 2048 + 512, 2048, 2048, 2048], model="mx", clock=clock
    ) as vb:
        with DynamixelArm("bento", vb.port, timeout_ms=50) as arm:
            assert arm.read().position[1] == pytest.approx(math.pi / 4)  # 512 counts of 360/4096 degrees
            before = dict(vb.requests)
            arm.read()
            assert arm.command([0, 100, 0, 0, -100], "mx").tolist() == [0, 100, 0, 0, -100]
            assert all(vb.requests[i] - before[i] == 2 for i in before)  # a step: one read, one write per servo
            assert vb.value(2, "goal_position") == 2700 and vb.value(5, "goal_position") == 1900
            clock.advance(0.1)  # 100 units of 0.114 rpm: 68.4 deg/s, 77.8 counts in 0.1 s
            assert arm.read().position[1] == pytest.approx(BENTO_ARM.from_counts(2048 + 512 + 78))


def test_bento_on_protocol_2_limits_then_a_mid_run_fault():
    clock, dt = ManualClock(), 0.01
    lo, hi = np.array(BENTO_ARM.count_limits).T
    with VirtualDynamixelBus(2, ids=[1, 2, 3, 4, 5], clock=clock) as vb:  # the servos' own limits: 0..4095
        arm = DynamixelArm("bento", vb.port, protocol=2.0, timeout_ms=100, horizon_s=dt)
        with arm:
            assert arm.describe()["protocol"] == 2.0 and arm.native_unit == "mx2"
            top = np.array([10.0, 10.0, -10.0, -10.0, 10.0])  # rad/s: cropped to 149 units, 3.57 rad/s
            for _ in range(130):  # (near a limit a command is cropped to reach it in 10 ms + the 80 ms watchdog)
                arm.read()
                arm.command(top)
                clock.advance(dt)
                counts = BENTO_ARM.to_counts(arm.read().position)
                assert (counts >= lo).all() and (counts <= hi).all()
            assert (np.abs(counts - np.where(top > 0, hi, lo)) <= 2).all()  # at the limits, none past
            for _ in range(3):
                arm.read()
                arm.command(-top)
                clock.advance(dt)
            arm.bus.timeout_ms = 5  # a low-latency adapter's timeout, for the fault only (this host answers late
            waits = record_waits(arm.bus)  # now and then); then the elbow stops answering mid-run
            vb.drop(2)
            start, before, t0 = len(vb.log), vb.requests[2], time.perf_counter()
            with pytest.raises(DynamixelError, match=f"servo 2 \\(elbow\\) on {vb.port}") as e:
                arm.read()
                arm.command(-top)
            elapsed = time.perf_counter() - t0
            assert (e.value.sid, e.value.joint, e.value.port) == (2, "elbow", vb.port)
            # the stated time: the elbow's three read tries and its torque-off try, each waiting 5 ms plus the
            # status packet's transmit time (19 bytes for the 8-byte read, 11 for a write, at 0.01 ms a byte):
            # 20.7 ms of waiting for the dead servo (and under 1 s of wall time however loaded the host)
            assert settled_requests(vb, 2, before, 4) == 3 + 1
            assert {round(w, 6) for w in waits} == {5.19, 5.11} and SDK_TIMEOUT_MS == 34.0
            assert 0.015 <= elapsed < 30.0  # a hang guard only: the time is the counted waits above
            zero = {w[2]: w[0] for w in vb.writes(name="goal_velocity") if w[0] >= start and w[4] == 0}
            off = {w[2]: w[0] for w in vb.writes(name="torque") if w[0] >= start and w[4] == 0}
            assert set(zero) == set(off) == {1, 3, 4, 5} and max(zero.values()) < min(off.values())
            assert all(vb.value(i, "torque") == 0 for i in (1, 3, 4, 5))
        arm.close()  # a no-op after the fault
        with pytest.raises(DynamixelError, match="servo 2"):
            arm.read()


def test_dynamixel_arm_configuration_errors():
    with pytest.raises(KeyError, match="no Dynamixel profile 'bent'"):
        DynamixelArm("bent", "/dev/null")
    with pytest.raises(ValueError, match="no Protocol 2.0 variant"):
        DynamixelArm("smart_arm", "/dev/null", protocol=2.0)
    with pytest.raises(ValueError, match="no joint 'wrist'"):
        DynamixelArm("smart_arm", "/dev/null", joints={"wrist": 3})
    with pytest.raises(ValueError, match="servo id of joint 'elbow'"):
        DynamixelArm("smart_arm", "/dev/null", joints={"elbow": 300})
    with pytest.raises(ValueError, match="distinct"):
        DynamixelArm("smart_arm", "/dev/null", joints={"elbow": 3, "hand": 3})
    with pytest.raises(ValueError, match="limits of joint 'elbow'"):
        DynamixelArm("smart_arm", "/dev/null", limits={"elbow": (800, 200)})
    with pytest.raises(ValueError, match="limits of joint 'elbow'"):
        DynamixelArm("smart_arm", "/dev/null", limits={"elbow": (0, 2000)})
    with pytest.raises(ValueError, match=r"joints \['hand'\] not on this arm"):
        DynamixelArm("smart_arm", "/dev/null", joints=["elbow"], limits={"hand": (512, 600)})
    arm = DynamixelArm("smart_arm", "/dev/null", joints=["wrist_flexion", "elbow"], limits={"elbow": (300, 700)})
    assert arm.joints == ("elbow", "wrist_flexion") and arm.ids == (2, 4)  # the profile's order and ids
    assert arm.limits[0] == pytest.approx(SMART_ARM.from_counts([300, 700]))
    slow = DynamixelArm("smart_arm", "/dev/null", max_speed=100)  # a lab's lower cap than the servo's 1023
    assert slow.to_native(np.array([5.0, -5.0, 0.5, 0.0, 0.0])).tolist() == [100, -100, 43, 0, 0]
    with pytest.raises(DynamixelError, match="cannot open /nonexistent"):
        DynamixelArm("bento", "/nonexistent/ttyUSB9").read()


class _Witness(Hook):
    """A hook that reads the virtual servos when it hears of the stop and when it is closed."""

    name = "witness"

    def __init__(self, vb) -> None:
        self.vb, self.seen = vb, {}

    def servos(self) -> list[tuple[int, bool]]:
        """Per servo: (torque enabled, held: its last goal a goal position alone, zero velocity; a velocity is a
        goal at a limit and a moving speed in one write)."""
        out = []
        for i in self.vb.ids:
            rows = self.vb.writes(i)
            goals = [r[0] for r in rows if r[3] == "goal_position"]
            held = bool(goals) and goals[-1] not in {r[0] for r in rows if r[3] == "moving_speed"}
            out.append((self.vb.value(i, "torque"), held))
        return out

    def end(self, t, reason, summary) -> None:
        self.seen["end"] = self.servos()

    def close(self) -> None:
        self.seen["close"] = self.servos()


def test_the_safe_stop_stops_the_arm_before_the_checkpoint_the_hooks_and_their_close(tmp_path, monkeypatch):
    """Session.run's order: the arm at zero velocity and torque off first; then the checkpoint is written, the
    hooks hear of the stop and are closed (a recorder's close may wait up to 60 s: the arm must not)."""
    from myolearn.live.assembly import run_live
    from myolearn.runtime.live.session import Session

    write = Session._write_checkpoint
    at_save = {}
    with VirtualDynamixelBus(1, ids=[1, 2, 3, 4, 5], positions=[512] * 5) as vb:
        witness = _Witness(vb)

        def witnessed(self, path):
            at_save["servos"] = witness.servos()
            return write(self, path)

        monkeypatch.setattr(Session, "_write_checkpoint", witnessed)
        r = run_live(
            {
                "console": {"enabled": False},
                "loop": {"watchdog_periods": 1000, "realtime": False},
                "preset": "pilarski2011/goal",
                "rate": 50.0,
                "duration": 1.0,
                "arm": {"kind": "dynamixel", "profile": "smart_arm", "port": vb.port, "timeout_ms": 20.0},
                "save": str(tmp_path / "ck.npz"),
            },
            echo=lambda s: None,
            hooks=[witness],
        )
        assert r.ok and r.summary["steps"] == 50
        moved = [w for w in vb.writes(name="moving_speed") if w[4] != 0]
        assert moved, "the run never moved a joint: the test would prove nothing"
        stopped = [(0, True)] * 5
        assert at_save["servos"] == stopped  # torque off and holding before the checkpoint is written
        assert witness.seen == {"end": stopped, "close": stopped}
