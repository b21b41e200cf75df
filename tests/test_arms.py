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


@pytest.mark.data
def test_bento_counts_cover_the_real_logs(shared_data):
    rec = load_bento_log(shared_data / "bento_arm_logs" / "2023_09_14_124801_dynavalues.csv")
    lim = BentoArm.count_limits()
    assert (rec.data >= lim[:, 0]).all() and (rec.data <= lim[:, 1]).all()
    ang = BentoArm.from_counts(rec.data)
    assert np.array_equal(BentoArm.counts(ang), rec.data.astype(int))
    assert BentoArm.counts([0.0])[0] == 2048


# ---------------------------------------------------------------------------- profiles and kinematics
def test_profiles_agree_with_the_models():
    from myolearn.arms import BENTO_ARM, SMART_ARM

    per = np.radians(300 / 1024)  # an AX-12 count
    sim = SmartArm().limits
    prof = SMART_ARM.limits_rad()
    assert (prof[:, 0] >= sim[:, 0] - 1e-12).all() and (prof[:, 1] <= sim[:, 1] + 1e-12).all()  # never wider
    counts = np.array(SMART_ARM.count_limits)
    near = np.abs(prof - sim) < per + 1e-9  # within a count of the model's limits ...
    assert (near | (counts == 0) | (counts == 1023)).all()  # ... or at the end of the servo's range
    assert SMART_ARM.count_limits[1] == (171, 853)  # +-100 degrees = +-341.3 counts about 512
    assert np.allclose(BentoArm().limits, (np.array(BENTO_ARM.count_limits) - 2048) * 2 * np.pi / 4096)
    assert SmartArm.native_unit == "ax12" and BentoArm.native_unit == "mx" and ThreeJointArm.native_unit == "rad/s"


def test_kinematics_is_json_with_every_joint_once():
    import json

    for cls in (SmartArm, ThreeJointArm, BentoArm):
        chain = cls().kinematics()
        assert json.loads(json.dumps(chain)) == chain
        driven = [e["joint"] for e in chain if e["type"] != "fixed"]
        assert sorted(driven) == sorted(cls().names)
        assert sum(e["type"] == "gripper" for e in chain) == 1 and chain[-1]["type"] == "fixed"
        for e in chain:
            if e["type"] == "revolute":
                assert np.linalg.norm(e["axis"]) == pytest.approx(1.0)
        chain[0]["translation"][0] = 99.0  # a copy: the arm's own chain is untouched
        assert cls().kinematics()[0]["translation"][0] != 99.0


angles = st.lists(st.floats(-3.2, 3.2), min_size=5, max_size=5)


@given(angles)
def test_smart_arm_chain_agrees_with_smart_arm_fk(q):
    assert np.allclose(SmartArm().forward(q)[-1], smart_arm_fk(q), atol=1e-12)


def _ikpy_bento_tip(q):
    """brachIOplexus's ikpy chain (inverse_kinematics.py), cm: each link is translation, then its fixed
    roll-pitch-yaw, then its joint's rotation, composed as ikpy does (4x4 frames)."""

    def T(t=(0, 0, 0), roll=0.0, axis=None, a=0.0):
        M = np.eye(4)
        M[:3, 3] = t
        c, s = np.cos(roll), np.sin(roll)
        R = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
        if axis is not None:
            k = np.array(axis, float)
            K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
            R = R @ (np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K)
        M[:3, :3] = R
        return M

    links = [
        T((0, 0, 32)),
        T((12, 0, 0)),
        T((0, 0, -6.99), np.pi, (0, 0, 1), q[0]),
        T((2.9, 0, 12.503), 0, (0, 1, 0), q[1]),
        T((15.123, 0, -0.225), 0, (1, 0, 0), q[2]),
        T((4.38, 0, 0.065), 0, (0, 1, 0), q[3]),
        T((8.43, 0, 0.073), np.pi),
        T((10.52, -0.092, 0)),
    ]
    M = np.eye(4)
    for L in links:
        M = M @ L
    return M[:3, 3] / 100


@given(angles)
def test_bento_chain_is_brachioplexus_ikpy_chain(q):
    assert np.allclose(BentoArm().forward(q)[-1], _ikpy_bento_tip(q), atol=1e-12)


def test_forward_kinematics_by_hand():
    tip = BentoArm().forward(np.zeros(5))[-1]  # the ikpy numbers summed by hand (cm)
    assert np.allclose(
        tip,
        [(12 + 2.9 + 15.123 + 4.38 + 8.43 + 10.52) / 100, -0.00092, (32 - 6.99 - 12.503 + 0.225 - 0.065 - 0.073) / 100],
        atol=1e-12,
    )
    arm = ThreeJointArm()
    straight = arm.forward([0.0, 0.0, 0.0])  # elbow straight: the forearm and hand hang below the shoulder
    assert np.allclose(straight[1], [0, 0.098, 0.100]) and np.allclose(
        straight[-1], [0, 0.098, 0.100 - 0.105 - 0.05595 - 0.05775]
    )
    bent = arm.forward([np.pi / 2, 0.0, 1.0])  # elbow at 90 degrees: forearm and hand forward along x
    assert np.allclose(bent[-1], [0.05595 + 0.05775, 0.098, 0.100 - 0.105], atol=1e-12)


def test_gripper_opening_maps_to_the_finger_tips():
    arm = SmartArm()
    for hand, width in ((0.0, 0.0), (0.5, 0.03), (1.0, 0.06), (2.0, 0.06), (-1.0, 0.0)):
        pts = arm.forward([0, 0, 0, 0, hand], fingers=True)
        assert np.linalg.norm(pts[-2] - pts[-1]) == pytest.approx(width, abs=1e-12)
        assert np.allclose((pts[-2] + pts[-1]) / 2, pts[-3])  # the fingers end at the tip
    b = BentoArm()  # brachIOplexus's hand_states: closed -0.15 rad, open 1.1428 rad
    closed, open_ = (b.forward([0, 0, 0, 0, h], fingers=True) for h in (-0.15, 1.1428))
    assert np.linalg.norm(closed[-2] - closed[-1]) == pytest.approx(0.0, abs=1e-12)
    assert np.linalg.norm(open_[-2] - open_[-1]) == pytest.approx(0.08)
    with pytest.raises(ValueError, match="one value per joint"):
        b.forward([0.0, 0.0])
    with pytest.raises(ValueError, match="not finite"):
        b.forward([0.0, np.nan, 0, 0, 0])
