"""The papers' Gymnasium environments: Gymnasium's checker, the documented tables, the joints' order, rewards."""

from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from myolearn.control import session_2011
from myolearn.control.envs import SmartArmEnv, WristEnv

DEG100 = math.radians(100)  # the Smart Arm's elbow and wrist flexion limits (+-100 degrees)
AX12_RAD_PER_S = 0.111 * 2 * math.pi / 60  # rad/s per AX-12 speed unit (0.111 rpm; the AX-12 manual)
#: the 2011 activities' (elbow, wrist flexion) targets in rad: reach, relax, retract (the README)
POSES_2011 = {(0.2, -0.6), (0.9, 0.0), (1.5, 0.6)}


@pytest.fixture(scope="module")
def session():
    return session_2011(20.0)


@pytest.mark.parametrize(
    "make",
    [lambda s: SmartArmEnv(s), lambda s: SmartArmEnv(s, reward="human"), lambda s: WristEnv()],
    ids=["smart-arm-goal", "smart-arm-human", "wrist"],
)
def test_environments_pass_gymnasium_checker(make, session):
    env = make(session)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # it recommends a [-1, 1] action range; ours are the papers' units
        check_env(env, skip_render_check=True)
    o1, _ = env.reset(seed=11)
    o2, _ = env.reset(seed=11)
    assert np.array_equal(o1, o2)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full(env.action_space.shape, np.nan))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.zeros(env.action_space.shape[0] + 1))


def _table(doc: str, section: str) -> list[list[str]]:
    """The rows (cells) of the Markdown table under ``## <section>`` of a docstring."""
    text = doc.split(f"## {section}", 1)[1].split("## ", 1)[0]
    rows = [
        [c.strip() for c in line.strip().strip("|").split("|")]
        for line in text.splitlines()
        if line.strip().startswith("|")
    ]
    return [r for r in rows[1:] if not set(r[0]) <= set("-")]  # without the header and the rule


@pytest.mark.parametrize("env", [SmartArmEnv(session_2011(10.0)), WristEnv()], ids=["smart-arm", "wrist"])
def test_the_docstring_tables_are_the_spaces(env):
    """Gymnasium-style sections: each row of the action and observation tables gives its entry's range."""
    doc = type(env).__doc__
    for section, space in (("Action Space", env.action_space), ("Observation Space", env.observation_space)):
        rows = _table(doc, section)
        assert [int(r[0]) for r in rows] == list(range(space.shape[0])), section
        for r in rows:
            i, lo, hi = int(r[0]), float(r[2]), float(r[3])
            assert (lo, hi) == pytest.approx((space.low[i], space.high[i]), abs=5e-4), (section, r)
            assert r[4], f"{section} row {i} has no unit"


def test_smart_arm_observation_and_action_share_the_joints_order(session):
    """Both are (elbow, wrist flexion): commanding one joint moves the observation's entry of the same index."""
    env = SmartArmEnv(session)
    assert env.observation_space.low[:2] == pytest.approx([-DEG100] * 2, abs=1e-3)
    assert [env.arm.names[j] for j in env.joints] == ["elbow", "wrist_flexion"]
    for moved in (0, 1):
        obs, info = env.reset(seed=3)
        assert obs[:2].tolist() == [0.0, 0.0]
        a = np.zeros(2)
        a[moved] = 600.0
        for _ in range(200):  # 1 s
            obs, r, term, trunc, info = env.step(a)
        still = 1 - moved
        assert obs[still] == 0.0 and obs[moved] > 0.5  # only the commanded joint moved
        p = env.arm.position
        assert obs[0] == np.float32(p[env.arm.index("elbow")]) and obs[1] == np.float32(
            p[env.arm.index("wrist_flexion")]
        )
        # 600 units is 6.97 rad/s: past its lag (tens of ms) it moves about that far in 1 s, within the limit
        assert obs[moved] == pytest.approx(min(600 * AX12_RAD_PER_S * 1.0, DEG100), rel=0.05)


def test_smart_arm_targets_and_goal_reward(session):
    """The targets come in the same order (the 2011 poses), and the goal reward is +1 only within 0.1 rad of both."""
    env = SmartArmEnv(session)
    env.reset(seed=5)
    seen = set()
    for _ in range(2000):
        obs, r, *_, info = env.step([0.0, 0.0])  # the arm stays at rest, (0, 0)
        tg = tuple(round(float(v), 6) for v in info["targets"])
        seen.add(tg)
        assert r == (1.0 if abs(tg[0]) <= 0.1 and abs(tg[1]) <= 0.1 else -0.5)
    assert seen <= POSES_2011 and len(seen) >= 1


def test_wrist_env_reward_is_wrist_error():
    env = WristEnv()
    env.reset(seed=0)
    for _ in range(300):
        _, r, *_rest, info = env.step([0.0])
        assert r == pytest.approx(-abs(info["wrist_target"] - env.arm.position[2]))


def test_wrist_env_observation_order():
    """(elbow, hand, wrist, elbow velocity, hand velocity, ch1 - ch2, ch3 - ch4): the action moves entry 2, the
    EMG differences are the user's."""
    env = WristEnv()
    obs, _ = env.reset(seed=1)
    assert obs[2] == 0.0
    for _ in range(15):  # 0.5 s at +3 rad/s
        obs, *_ = env.step([3.0])
        p, v = env.arm.position, env.arm.velocity
        assert np.array_equal(obs[:5], np.float32([p[0], p[1], p[2], v[0], v[1]]))
        assert np.array_equal(obs[5:], env.emg_diff.astype(np.float32))
    assert 0.5 < obs[2] <= 1.5  # at most 3 rad/s for 0.5 s
    with pytest.raises(ValueError, match="one finite wrist velocity"):
        env.step([1.0, 2.0])


def test_the_docstrings_name_the_units():
    for cls in (SmartArmEnv, WristEnv):
        for section in (
            "Description",
            "Action Space",
            "Observation Space",
            "Rewards",
            "Starting State",
            "Episode End",
            "Arguments",
        ):
            assert re.search(rf"^\s*## {section}\s*$", cls.__doc__, re.M), (cls.__name__, section)
