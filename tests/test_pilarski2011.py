"""The 2011 replication: the paper's configuration, a short run that must beat a still arm, the metrics the
code gave before the experiment driver, and its checkpoints, which the live presets take."""

from __future__ import annotations

import json

import numpy as np
import pytest

from myolearn.config import ConfigError
from myolearn.experiments.live import build_session, load_live_config, run_live
from myolearn.experiments.pilarski2011 import (
    MYO_POSES,
    REPLICATION,
    Config2011,
    Task2011,
    dymnz_session,
    evaluate,
    myo_session,
    simulated_session,
)
from myolearn.experiments.presets import PRESETS
from myolearn.experiments.presets.pilarski2011 import AC2011Params, learner_2011
from myolearn.learn import ActorCritic
from myolearn.runtime import load_learners
from myolearn.runtime.checkpoint import compatibility, read_checkpoint

QUIET = {"console": {"enabled": False}, "loop": {"watchdog_periods": 1000}}


def test_papers_configuration():
    cfg = Config2011()
    task = Task2011(simulated_session(10.0, 0))
    tiles = task.tiles()
    assert (tiles.n_features, tiles.n_active) == (4_636_426, 101)
    ac = learner_2011(cfg, tiles, 0)  # the live preset's learner, with the replication's parameters
    assert ac.alpha_v == pytest.approx(0.1 / 101) and ac.alpha_mu == pytest.approx(0.01 / 101)
    assert ac.alpha_sigma == ac.alpha_mu and (ac.gamma, ac.lambda_v, ac.lambda_w) == (0.99, 0.3, 0.3)
    assert (ac.sigma_c, ac.sigma_min, ac.action_low[0], ac.action_high[0]) == (1023, 1, -1023, 1023)
    assert task.arm.dt == 0.005  # one step per 5 ms of data


def test_dymnz_session(shared_data):
    folder = shared_data / "dymnz_wrist"
    tr = dymnz_session([folder / "raw_S2WA_10_FLXEXTPROSUP_1.txt", folder / "raw_S2WA_10_FLXEXTPROSUP_2.txt"])
    te = dymnz_session([folder / "raw_S2WA_10_FLXEXTPROSUP_3.txt"], calib=tr)
    assert tr.rate == 200.0 and tr.metadata["joints"] == ("wrist_rotation", "wrist_flexion")
    assert np.abs(tr.data[:, 2:]).max() < np.deg2rad(100)  # wrist angles in rad
    assert np.percentile(np.abs(tr.data[:, :2]), 99) == pytest.approx(1.0, abs=0.05)
    assert np.array_equal(te.metadata["emg_scale"], tr.metadata["emg_scale"])  # test scaled like training


@pytest.mark.slow
def test_goal_policy_beats_a_still_arm(tmp_path):
    cfg = Config2011.quick(goal_steps=160_000, human_steps=20_000, stage_steps=25_000)
    m = REPLICATION.run(cfg, tmp_path / "run", progress=False, echo=lambda s: None)
    still = m["still_arm_test"]["on_target"]
    got = m["goal"]["test_on_target"]
    assert all(g > s + 0.2 for g, s in zip(got, still, strict=True)), (got, still)
    assert m["goal"]["test_both"] > m["still_arm_test"]["both"] + 0.3
    assert all(e < s for e, s in zip(m["goal"]["sigma_end"], m["goal"]["sigma_start"], strict=True))
    saved = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert len(saved["claims"]) == 4
    for f in ("report.html", "tracking_goal.png", "tracking_human.png", "mu_sigma.png", "config.json"):
        assert (tmp_path / "run" / f).exists()


def test_myo_session(shared_data):
    root = shared_data / "myo_readings" / "_readings_right_hand"
    tr = myo_session([root / "12345-1", root / "12345-2"])
    te = myo_session([root / "12345-3"], calib=tr)
    assert tr.rate == 200.0 and te.rate == 200.0  # the Myo's rate: one learning step per 5 ms
    assert set(map(tuple, np.unique(tr.data[:, 2:], axis=0).tolist())) == set(MYO_POSES.values())
    assert 5 * 60 < tr.duration < 7 * 60 and 2.5 * 60 < te.duration < 3.5 * 60


@pytest.mark.slow
def test_goal_policy_on_real_myo_emg(shared_data, tmp_path):
    cfg = Config2011.quick(goal_steps=160_000, human_steps=10_000, stage_steps=25_000, data=str(shared_data))
    m = REPLICATION.run(cfg, tmp_path / "run", progress=False, echo=lambda s: None)
    assert m["data"] == "myo_readings"
    still = m["still_arm_test"]
    # inside the target region (both joints within 0.1 rad) far more than an arm that never moves; the still
    # arm's wrist is on target whenever the pose keeps the wrist at 0 (rest, fist), so the elbow is the joint
    assert m["goal"]["test_both"] > still["both"] + 0.3
    assert m["goal"]["test_on_target"][0] > still["on_target"][0] + 0.3


def _without_seed(params: dict) -> dict:
    return {k: v for k, v in params.items() if k != "seed"}


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """20 s sessions, 3000 goal steps (500 per stage), 1000 of each human reward run."""
    cfg = Config2011.quick(session_s=20.0, goal_steps=3000, human_steps=1000, stage_steps=500)
    out = tmp_path_factory.mktemp("run2011")
    printed: list[str] = []
    return cfg, out, REPLICATION.run(cfg, out, progress=False, echo=printed.append), printed


#: what the replication gave on ``short_run``'s configuration before the experiment driver (commit 795bac9):
#: run -> (test on-target fractions per joint, both, sigma at the end, presses)
RECORDED_2011 = {"goal": ([0.0, 0.05375], 0.0, [520.1701324732691, 506.6969881611638], [0]),
                 "human": ([0.0, 0.11875], 0.0, [0.0, 0.0], [5]),
                 "human_long_trace": ([0.0, 0.12225], 0.0, [0.0, 0.0], [5])}


def test_the_metrics_are_those_of_the_code_before_the_driver(short_run):
    _, out, m, printed = short_run
    for run, (on, both, sigma_end, presses) in RECORDED_2011.items():
        got = m[run]
        assert got["test_on_target"] == pytest.approx(on, rel=1e-9) and got["test_both"] == both, run
        assert got["sigma_end"] == pytest.approx(sigma_end, rel=1e-9) and got["presses"] == presses, run
    assert m["human_long_trace"]["final_reward_mean"] == pytest.approx(-0.1512801292142833, rel=1e-9)
    assert m["still_arm_test"] == {"on_target": [0.0, 0.5], "both": 0.0}
    assert [c["held"] for c in m["claims"]] == [False, False, True, False]
    # the driver's printed summary: the table, then each claim
    text = "\n".join(printed)
    assert text.startswith("run ") and "arm never moves" in text and "claims: 1 of 4 held" in text
    assert json.loads((out / "metrics.json").read_text()) == json.loads(json.dumps(m))


def test_checkpoints_are_the_live_presets_learners(short_run):
    """Each trained learner is saved as the live preset's learner; ``myolearn live`` goes on with it."""
    cfg, out, m, _ = short_run
    files = {"goal.npz": "pilarski2011/goal", "human.npz": "pilarski2011/human",
             "human-long-trace.npz": "pilarski2011/human"}
    assert {f: d["preset"] for f, d in m["checkpoints"].items()} == files
    assert sorted(p.name for p in (out / "checkpoints").iterdir()) == sorted(files)
    for file, name in files.items():
        path = out / "checkpoints" / file
        got = load_learners(path)
        assert list(got) == ["actor_critic"] and isinstance(got["actor_critic"], ActorCritic)
        # saved after training, before the evaluation: an action from start(), then one per training step
        assert got["actor_critic"].steps == 1 + (3000 if file == "goal.npz" else 1000)
        live = load_live_config({"preset": name, "controller": {"learner": cfg.part(AC2011Params).to_json()}})
        fresh = PRESETS[name].learners(live)
        assert list(fresh) == ["actor_critic"]
        assert compatibility(fresh["actor_critic"], got["actor_critic"]) == []
        # the same class, tile coder and parameters (the seed aside: the replication's is per trial)
        assert _without_seed(got["actor_critic"].params()) == _without_seed(fresh["actor_critic"].params())
        assert read_checkpoint(path)[0]["extra"]["config"] == cfg.to_json()
    # exactly the trained learner: the replication's evaluation on its training session, run again from the
    # checkpoint, gives the run's numbers (a fresh learner would not)
    train = simulated_session(cfg.session_s, cfg.seed * 1000 + 1)
    ac = load_learners(out / "checkpoints" / "goal.npz")["actor_critic"]
    assert evaluate(Task2011(train), ac)["on_target"] == m["goal"]["train_on_target"]
    assert evaluate(Task2011(train), learner_2011(cfg, Task2011(train).tiles(), 0))["on_target"] != \
        m["goal"]["train_on_target"]


def test_the_lab_goes_live_with_what_the_replication_learned(short_run, tmp_path):
    _, out, _, _ = short_run
    ck = out / "checkpoints" / "goal.npz"
    r = run_live({**QUIET, "preset": "pilarski2011/goal", "duration": 0.5, "input": {"kind": "simulated",
                  "speed": 4.0, "minutes": 0.5}, "controller": {"checkpoint": str(ck), "learn": False},
                  "save": str(tmp_path / "after.npz")}, echo=lambda s: None)
    assert r.ok and r.summary["steps"] == 100  # 0.5 s at 200 Hz
    before = load_learners(ck)["actor_critic"].get_state()
    after = load_learners(tmp_path / "after.npz")["actor_critic"]
    assert after.steps > 3001  # it went on from the checkpoint's step count
    for key in ("W_rows", "W_vals"):  # learning off: what was learned, unchanged
        assert np.array_equal(after.get_state()[key], before[key])
    # a 2011 checkpoint is refused by a preset of another kind, before anything moves
    with pytest.raises(ConfigError, match="controller.checkpoint.*goal.npz"):
        build_session(load_live_config({**QUIET, "preset": "pilarski2013/w-predictive-acrl",
                                        "controller": {"checkpoint": str(ck)}}))
