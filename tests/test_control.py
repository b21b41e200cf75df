"""Rewards, targets, simulated subject and trainer, and the papers' environments."""

from __future__ import annotations

import numpy as np
import pytest

from myolearn.arms import ThreeJointArm
from myolearn.control import (
    ELBOW_ENDPOINTS,
    HAND_ENDPOINTS,
    MAV_SCALE,
    ErrorReward,
    GoalReward,
    HumanRewardTrace,
    SplicedEMG,
    Subject2013,
    SyntheticEMG,
    WristTarget,
    session_2011,
)
from myolearn.control.trainer import SimulatedTrainer


def test_goal_and_error_rewards():
    g = GoalReward()
    assert g([0.5, 1.0], [0.55, 0.95]) == 1.0  # both within 0.1 rad
    assert g([0.5, 1.0], [0.65, 1.0]) == -0.5
    assert ErrorReward()(0.2, -0.3) == pytest.approx(-0.5)


def test_human_trace_is_the_papers_recursion():
    tr = HumanRewardTrace(decay=0.01, threshold=1e-3)
    assert tr(0.5) == 0.5
    assert tr(0.0) == pytest.approx(0.005)  # 0.01 * 0.5
    assert tr(0.0) == 0.0  # 5e-5 is below the threshold: held at zero
    long = HumanRewardTrace(decay=0.99)
    long(0.5)
    assert sum(1 for _ in range(2000) if long(0.0) != 0.0) > 300


def test_wrist_target_papers_examples():
    wt = WristTarget()
    e, b = ELBOW_ENDPOINTS["extended"], ELBOW_ENDPOINTS["bent"]
    assert wt(e, HAND_ENDPOINTS["open"]) < -1.0  # open hand, extended elbow: palm down
    assert wt(0.8, 0.5) < -1.0  # between endpoints the target is kept
    assert wt(b, HAND_ENDPOINTS["open"]) > 1.0  # open hand, bent elbow: palm up
    assert wt(b + 0.09, 0.95) > 1.0 and wt.pose == ("bent", "open")
    assert wt(e, HAND_ENDPOINTS["closed"]) == 0.0


def test_synthetic_emg_amplitude():
    x = SyntheticEMG(3, 1000.0, seed=0).samples(np.array([0.0, 0.5, 1.0]), 50_000)
    mav = np.abs(x).mean(axis=0) / MAV_SCALE
    assert np.allclose(mav, [0.02, 0.52, 1.02], atol=0.03)
    f = np.abs(np.fft.rfft(x[:, 2]))
    freqs = np.fft.rfftfreq(len(x), 1e-3)
    assert f[(freqs > 50) & (freqs < 400)].mean() > 10 * f[freqs < 5].mean()  # band-limited


def _drive(subject, seconds=240.0):
    """Close the loop: subject -> EMG -> proportional control -> arm; fraction of time on the cued pose."""
    arm = ThreeJointArm(dt=subject.dt)
    on, settled = 0, 0
    last_cue_t = 0.0
    for _ in range(int(seconds / subject.dt)):
        st = subject.step(arm.position[0], arm.position[1])
        if st.new_cue:
            last_cue_t = subject.t
        mav = np.abs(st.emg).mean(axis=0) / MAV_SCALE
        arm.step([subject.control(mav[0] - mav[1]), subject.hand_control(mav[2] - mav[3]), 0.0])
        if subject.t - last_cue_t > 3.0:  # judge after reaction and movement
            settled += 1
            on += (
                abs(arm.position[0] - ELBOW_ENDPOINTS[st.cue[0]]) < 0.1
                and abs(arm.position[1] - HAND_ENDPOINTS[st.cue[1]]) < 0.1
            )
    return on / settled


def test_subject_reaches_cued_poses():
    s = Subject2013(seed=3)
    assert _drive(s) > 0.9
    # cues every 5-15 s
    s2 = Subject2013(seed=4)
    times = [s2.t for _ in range(30 * 600) if s2.step(0.5, 0.5).new_cue]
    gaps = np.diff(times)
    assert 5.0 - 1e-9 <= gaps.min() and gaps.max() <= 15.0 + 1 / 30


@pytest.mark.data
def test_subject_with_spliced_real_emg(shared_data):
    emg = SplicedEMG.from_myo_session(shared_data / "myo_readings" / "_readings_right_hand" / "12345-1")
    assert emg.rate == 200.0
    s = Subject2013(seed=5, emg=emg)
    assert _drive(s) > 0.8


def test_session_2011_separates_activities():
    rec = session_2011(90.0, seed=1)
    assert rec.rate == 200.0
    s1, s2 = rec.channel("s1"), rec.channel("s2")
    settled = np.r_[False, rec.labels[1:] == rec.labels[:-1]]
    for lab, sign in ((1, (-1, 1)), (2, (1, -1))):  # reach: TRI/WF; retract: BI/WE
        m = (rec.labels == lab) & settled
        assert np.sign(np.median(s1[m])) == sign[0] and np.sign(np.median(s2[m])) == sign[1]
    assert np.abs(np.median(s1[rec.labels == 0])) < 0.1
    gaps = np.diff(np.flatnonzero(np.diff(rec.labels) != 0))
    assert np.all(gaps == 2000)  # a new activity every 10 s at 200 Hz


def test_trainer_is_sparse_delayed_and_mostly_right():
    tr = SimulatedTrainer(dt=0.005, seed=0)
    presses = []
    for k in range(200 * 120):  # 2 minutes: off target for 10 s, on target for 10 s
        off = (k // 2000) % 2 == 0
        r = tr([0.5 if off else 0.0], [0.0])
        if r:
            presses.append((k, r, off))
    rate = len(presses) / 120
    assert 0.3 < rate < 1.5  # sparse: about one press a second at most
    ks = np.array([p[0] for p in presses])
    assert np.diff(ks).min() * 0.005 >= 0.4  # refractory
    right = [(r < 0) == off for k, r, off in presses if (k % 2000) > 400]  # well after each switch
    assert 0.75 < np.mean(right) < 0.99  # sometimes inconsistent
