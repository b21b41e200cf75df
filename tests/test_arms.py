"""Arms: limits under any command stream, kinematics by hand, native units, delay and lag."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from myolearn.arms import (
    AX12_RAD_PER_S_PER_UNIT,
    BentoArm,
    JointSpec,
    ServoModel,
    SmartArm,
    ThreeJointArm,
    smart_arm_fk,
)
from myolearn.io import load_bento_log

cmds = st.lists(st.lists(st.floats(-1e6, 1e6), min_size=5, max_size=5), min_size=1, max_size=200)


@given(cmds, st.sampled_from([SmartArm, ThreeJointArm, BentoArm]))
def test_joints_never_leave_limits_or_exceed_velocity(stream, cls):
    arm = cls()
    n = len(arm.names)
    for c in stream:
        p = arm.step(c[:n])
        assert (p >= arm.limits[:, 0]).all() and (p <= arm.limits[:, 1]).all()
        assert (np.abs(arm.velocity) <= arm.servo.vmax + 1e-12).all()


@given(st.lists(st.floats(-5000, 5000), min_size=5, max_size=5))
def test_ax12_commands_are_cropped(units):
    arm = SmartArm()
    for _ in range(50):
        arm.command(units)
    assert (np.abs(arm.velocity) <= 1023 * AX12_RAD_PER_S_PER_UNIT + 1e-12).all()
    assert SmartArm.to_units([100.0, -100.0]).tolist() == [1023, -1023]


def test_ax12_speed_unit():
    """0.111 rpm per unit: 1023 units is about 114 rpm = 11.9 rad/s."""
    assert 1023 * AX12_RAD_PER_S_PER_UNIT == pytest.approx(11.89, abs=0.01)
    arm = SmartArm(dt=0.005)
    arm.reset([0, -1.0, 0, 0, 0.5])
    for _ in range(100):  # 0.5 s at 200 units
        arm.command([0, 200, 0, 0, 0])
    # after the 20 ms lag settles, the elbow moves at 200 * 0.01162 = 2.32 rad/s
    assert arm.velocity[1] == pytest.approx(200 * AX12_RAD_PER_S_PER_UNIT, rel=1e-3)


def test_smart_arm_kinematics_by_hand():
    l1, l2, l3 = 0.163, 0.128, 0.095
    h = np.pi / 2
    cases = {
        (0, 0, 0, 0, 0): (0, 0, l1 + l2 + l3),  # straight up
        (0, h, 0, 0, 0): (l2 + l3, 0, l1),  # forearm and hand horizontal along x
        (h, h, 0, 0, 0): (0, l2 + l3, l1),  # turned a quarter to y
        (0, h, 0, h, 0): (l2, 0, l1 - l3),  # hand pointing down
        (0, h, h, h, 0): (l2, l3, l1),  # wrist rotated: the flexion now bends toward +y
    }
    for q, expect in cases.items():
        assert np.allclose(smart_arm_fk(q), expect, atol=1e-12), q
    arm = SmartArm()
    assert np.allclose(arm.end_effector(), (0, 0, l1 + l2 + l3))


def test_transport_delay_and_lag():
    s = ServoModel([JointSpec("j", -10, 10, 5.0, tau=0.0, delay=0.1)], dt=0.01)
    moved = [s.step([1.0])[0] for _ in range(20)]
    assert np.allclose(moved[:10], 0.0)  # 10 steps of 10 ms: nothing yet
    assert moved[10] == pytest.approx(0.01)
    lag = ServoModel([JointSpec("j", -10, 10, 5.0, tau=0.1)], dt=0.01)
    for _ in range(10):
        lag.step([1.0])
    assert lag.velocity[0] == pytest.approx(1 - np.exp(-1.0), rel=1e-9)  # one time constant: 63 %


def test_three_joint_arm_delay_is_visible():
    arm = ThreeJointArm()
    steps = 0
    while arm.position[2] == 0.0:
        arm.step([0.0, 0.0, 1.0])
        steps += 1
    assert steps == 2  # one step of transport delay, then it moves


def test_non_finite_command_refused():
    arm = ThreeJointArm()
    with pytest.raises(ValueError, match="'hand'"):
        arm.step([0.0, np.nan, 0.0])
    assert np.allclose(arm.position, arm.servo.position)


def test_bento_counts_cover_the_real_logs(shared_data):
    rec = load_bento_log(shared_data / "bento_arm_logs" / "2023_09_14_124801_dynavalues.csv")
    lim = BentoArm.count_limits()
    assert (rec.data >= lim[:, 0]).all() and (rec.data <= lim[:, 1]).all()
    ang = BentoArm.from_counts(rec.data)
    assert np.array_equal(BentoArm.counts(ang), rec.data.astype(int))
    assert BentoArm.counts([0.0])[0] == 2048
