"""The 2013 replication, short runs: what holds in a few minutes of learning, with margins; the metrics the code
gave before the experiment driver; its checkpoints, which the live presets take."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from myolearn.config import ConfigError
from myolearn.experiments import EXPERIMENTS
from myolearn.experiments.live import build_session, load_live_config, run_live
from myolearn.experiments.pilarski2013 import (
    ACRL,
    CONTROLLERS,
    Config2013,
    acrl_coder,
    lead_times,
    prediction_coder,
    predictions,
    run_2013,
    user_stream,
)
from myolearn.experiments.presets import PRESETS
from myolearn.experiments.presets.pilarski2013 import CONTROLLER_SLUGS, ACRL2013Params, Prediction2013Params
from myolearn.learn import ActorCritic, Horde
from myolearn.runtime import load_learners
from myolearn.runtime.checkpoint import compatibility, read_checkpoint

QUIET = {"console": {"enabled": False}, "loop": {"watchdog_periods": 1000}}


def test_tile_codings_are_the_papers():
    """ACRL: N = 3 and 5 with 5 tilings each, predictions: N = 4 and 9 with 8 tilings each, plus a bias."""
    assert prediction_coder().n_active == 17
    assert prediction_coder().n_features == 8 * 4**6 + 8 * 9**6 + 1
    for name in ACRL:
        c = acrl_coder(name)
        assert c.n_active == 11 and c.n_features == 5 * 3**c.n_inputs + 5 * 5**c.n_inputs + 1


def test_protocol_steps():
    """1.7 min of pre-learning and 21 min of learning at 30 Hz; 4 trials (the paper's Sec. II-D)."""
    rep = EXPERIMENTS["pilarski2013"].replication
    cfg = Config2013()
    assert round(cfg.prelearning_min * 60 * cfg.rate) == 3060 and round(cfg.learning_min * 60 * cfg.rate) == 37800
    assert rep.work(cfg) == 4 * (3060 + 37800)  # the progress bar counts the simulated user's steps


def test_lead_times_by_hand():
    rate = 10.0
    target = np.r_[np.zeros(40), np.ones(40)]
    early = np.r_[np.zeros(30), np.linspace(0, 1, 10), np.ones(40)]  # leaves at step 30, change at 40
    late = np.r_[np.zeros(43), np.linspace(0, 1, 10), np.ones(27)]
    assert lead_times(early, target, rate)[0] == pytest.approx(0.9)  # crosses 0.05 at step 31
    assert lead_times(late, target, rate)[0] < 0


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_quick_run_holds_across_seeds(seed, tmp_path):
    cfg = Config2013.quick(trials=1, learning_min=6.0, offline_passes=1.0, seed=seed)
    m = run_2013(cfg, tmp_path / "run", progress=False, echo=lambda s: None)
    on = m["online"]
    # Direct W-Predictive clearly above Full-Reactive ACRL over the last bins
    assert on["Direct W-Predictive"]["last_mean"] > on["Full-Reactive ACRL"]["last_mean"] + 0.1
    assert on["Direct W-Predictive"]["last_median"] > max(on[a]["last_median"] for a in ACRL)
    # the reactive controller lags, the direct predictive one anticipates
    assert on["Direct W-Reactive"]["lead_s_median"] < 0 < on["Direct W-Predictive"]["lead_s_median"] - 0.3
    # the prediction-driven ACRL improves within the short run
    assert on["W-Predictive ACRL"]["last_mean"] > on["W-Predictive ACRL"]["first_mean"] + 0.1
    claims = json.loads((tmp_path / "run" / "metrics.json").read_text())["claims"]
    assert len(claims) == 8 and all({"claim", "held", "values"} <= set(c) for c in claims)
    assert all(c["claim"].startswith("[quick-run check] ") for c in claims)  # a quick run's claims are checks


@pytest.mark.slow
def test_config_reruns_identically(tmp_path):
    """``replicate pilarski2013 --quick --trials 1``, then ``--config`` its config.json (the command line's path:
    EXPERIMENTS[name].configure, then run)."""
    exp = EXPERIMENTS["pilarski2013"]
    first = tmp_path / "a"
    exp.run(exp.configure(quick=True, trials=1), first, progress=False, echo=lambda s: None)
    again = tmp_path / "b"
    cfg = exp.configure(first / "config.json")
    assert cfg == Config2013.quick(trials=1)
    exp.run(cfg, again, progress=False, echo=lambda s: None)
    a = json.loads((first / "metrics.json").read_text())
    b = json.loads((again / "metrics.json").read_text())
    for n in CONTROLLERS:
        assert a["online"][n]["curve_mean"] == b["online"][n]["curve_mean"]
    html = (first / "report.html").read_text()
    assert "data:image/png;base64" in html and "Fidelity notes" in html and "claims" in html


def _without_seed(params: dict) -> dict:
    return {k: v for k, v in params.items() if k != "seed"}


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """1 min of learning (1800 steps at 30 Hz) after the 1.7 min (3060 steps) of pre-learning; 1.5 passes offline."""
    cfg = Config2013.quick(trials=1, learning_min=1.0, offline_passes=1.5, last_steps=600)
    out = tmp_path_factory.mktemp("run2013")
    return cfg, out, run_2013(cfg, out, progress=False, echo=lambda s: None)


#: what the replication gave on ``short_run``'s configuration before the experiment driver (commit 795bac9):
#: controller -> (online mean reward of the last 600 steps, offline's, online anticipation lead in s)
RECORDED_2013 = {
    "Direct W-Reactive": (-0.03075846778013562, -0.030758466926366926, -0.06666666666666667),
    "Direct W-Predictive": (-0.09764205652443053, -0.11687854553914534, -0.06666666666666667),
    "Full-Reactive ACRL": (-1.1854900887552149, -1.5472857089447722, -0.06666666666666667),
    "EH-Predictive ACRL": (-0.42915810153126926, -1.5406833389208452, -0.06666666666666667),
    "W-Predictive ACRL": (-0.7257166179572395, -0.7727606822678351, -0.06666666666666667),
}


def test_the_metrics_are_those_of_the_code_before_the_driver(short_run):
    _, out, m = short_run
    for name, (online, offline, lead) in RECORDED_2013.items():
        assert m["online"][name]["last_mean"] == pytest.approx(online, rel=1e-9), name
        assert m["offline"][name]["last_mean"] == pytest.approx(offline, rel=1e-9), name
        assert m["online"][name]["lead_s_median"] == pytest.approx(lead, rel=1e-9), name
    assert [c["held"] for c in m["claims"]] == [True, True, True, False, False, False, True, False]
    for c in m["claims"]:  # each claim states the paper's number, the threshold used and what was measured
        assert {"paper", "threshold", "here"} <= set(c["values"]), c["claim"]
    # viable is measured from the first step, over a 1000-step window: never before 1000 / 30 s (0.56 min)
    viable = m["claims"][0]["values"]["here"]
    assert 1000 / 30 / 60 <= viable["minutes_from_start"] <= 3.0
    assert viable["minutes_into_learning_phase"] == pytest.approx(viable["minutes_from_start"] - 1.7)
    html = (out / "report.html").read_text()
    assert html.index("Paper / here") < html.index("Summary (reward per step")  # the report opens with it
    assert m["protocol"] == {
        "steps_prelearning": 3060,
        "steps_learning": 1800,
        "rate_hz": 30.0,
        "trials": 1,
        "offline_steps": 2700,
    }


def test_checkpoints_are_the_live_presets_learners(short_run):
    cfg, out, m = short_run
    slugs = list(CONTROLLER_SLUGS)
    assert slugs == [
        "direct-w-reactive",
        "direct-w-predictive",
        "full-reactive-acrl",
        "eh-predictive-acrl",
        "w-predictive-acrl",
    ]
    files = {
        **{f"{s}.npz": f"pilarski2013/{s}" for s in slugs},
        **{f"{s}-offline.npz": f"pilarski2013/{s}" for s in slugs},
    }
    assert {f: d["preset"] for f, d in m["checkpoints"].items()} == files
    assert sorted(p.name for p in (out / "checkpoints").iterdir()) == sorted(files)
    live_options = {"predictions": cfg.part(Prediction2013Params).to_json(), "acrl": cfg.part(ACRL2013Params).to_json()}
    for file, name in files.items():
        path = out / "checkpoints" / file
        got = load_learners(path)
        controller = CONTROLLER_SLUGS[name.split("/")[1]]
        assert set(got) == ({"predictions", "acrl"} if controller in ACRL else {"predictions"})
        assert isinstance(got["predictions"], Horde) and all(
            isinstance(got[k], ActorCritic) for k in got.keys() - {"predictions"}
        )
        # the prediction learners saw every step once online (3060 + 1800 steps: 4859 transitions), and
        # pre-learning then 1.5 passes offline (3060 + 2700 steps)
        assert got["predictions"].steps[0] == (4859 if "offline" not in file else 5759)
        live = load_live_config({"preset": name, "controller": live_options})
        fresh = PRESETS[name].learners(live)
        assert set(fresh) == set(got)
        for k in fresh:
            assert compatibility(fresh[k], got[k]) == [], (file, k)
        if "offline" not in file:  # the same parameters as live (the offline study's alpha_sigma is 0.25)
            assert {k: _without_seed(v.params()) for k, v in got.items()} == {
                k: _without_seed(v.params()) for k, v in fresh.items()
            }
        # the live controller tiles the predictions' inputs as the replication did (a Horde does not hold its coder)
        ctl = PRESETS[name].live_parts(live, None, fresh)[3]
        live_coder = json.loads(json.dumps(ctl.predictions.coder.config()))
        assert read_checkpoint(path)[0]["extra"]["coders"]["predictions"] == live_coder


def test_checkpoints_hold_the_learned_predictions(short_run):
    """The online Horde is the one the run learned: learning the same session again gives its weights exactly."""
    cfg, out, _ = short_run
    T = 3060 + 1800
    _, horde = predictions(cfg, user_stream(cfg, cfg.seed * 1000), np.arange(T))
    saved = load_learners(out / "checkpoints" / "w-predictive-acrl.npz")["predictions"].get_state()
    mine = horde.get_state()
    assert set(saved) == set(mine) and len(mine["W_rows"]) > 100
    for k in mine:
        assert np.array_equal(saved[k], mine[k]), k
    offline = load_learners(out / "checkpoints" / "w-predictive-acrl-offline.npz")["predictions"].get_state()
    assert not np.array_equal(offline["W_vals"], mine["W_vals"])  # the offline study's learners are its own


def test_the_lab_goes_live_with_what_the_replication_learned(short_run, tmp_path):
    _, out, _ = short_run
    ck = out / "checkpoints" / "w-predictive-acrl.npz"
    r = run_live(
        {
            **QUIET,
            "preset": "pilarski2013/w-predictive-acrl",
            "duration": 1.0,
            "input": {"kind": "simulated", "speed": 4.0},
            "controller": {"checkpoint": str(ck), "learn": False, "prelearning_s": 0.0},
            "save": str(tmp_path / "after.npz"),
        },
        echo=lambda s: None,
    )
    assert r.ok and r.summary["steps"] == 30  # 1 s at 30 Hz
    before, after = load_learners(ck), load_learners(tmp_path / "after.npz")
    for name in ("predictions", "acrl"):
        for key in ("W_rows", "W_vals"):  # learning off: what was learned, unchanged
            assert np.array_equal(after[name].get_state()[key], before[name].get_state()[key]), (name, key)
    # another controller's checkpoint is refused before anything moves, naming the file and what differs
    with pytest.raises(ConfigError) as e:
        build_session(
            load_live_config(
                {**QUIET, "preset": "pilarski2013/eh-predictive-acrl", "controller": {"checkpoint": str(ck)}}
            )
        )
    assert "controller.checkpoint" in str(e.value) and "w-predictive-acrl.npz" in str(e.value)
    assert "number of inputs: expected 3, got 2" in str(e.value)


# ---------------------------------------------------------------------------- the paper's readings side by side
def test_per_axis_tiles_tile_each_input_alone():
    from myolearn.experiments.pilarski2013_readings import coder_for
    from myolearn.experiments.presets.pilarski2013 import STATE

    # by hand: d inputs x 2 resolutions x the tilings per resolution, plus the bias
    for name, d in (("Full-Reactive ACRL", 7), ("EH-Predictive ACRL", 3), ("W-Predictive ACRL", 2)):
        assert coder_for(STATE[name], (3, 5), 5, "per_axis").n_active == d * 2 * 5 + 1
        assert coder_for(STATE[name], (3, 5), 5, "joint").n_active == acrl_coder(name).n_active == 11
    from myolearn.experiments.presets.pilarski2013 import PRED_INPUTS

    assert coder_for(PRED_INPUTS, (4, 9), 8, "per_axis").n_active == 6 * 2 * 8 + 1
    with pytest.raises(ValueError, match="tiling"):
        coder_for(PRED_INPUTS, (4, 9), 8, "diagonal")


@settings(max_examples=40, deadline=None)
@given(
    x=st.lists(st.floats(0.0, 1.0), min_size=7, max_size=7),
    y=st.lists(st.floats(0.0, 1.0), min_size=7, max_size=7),
    moved=st.sets(st.integers(0, 6)),
)
def test_per_axis_features_of_an_input_depend_on_it_alone(x, y, moved):
    """Per axis, each input's 2 x 5 active tiles depend on that input alone: two observations that agree on
    k inputs share at least the bias and those k inputs' 10 tiles each."""
    from myolearn.experiments.pilarski2013_readings import coder_for
    from myolearn.experiments.presets.pilarski2013 import RANGES, STATE

    names = STATE["Full-Reactive ACRL"]
    lo = np.array([RANGES[n][0] for n in names])
    hi = np.array([RANGES[n][1] for n in names])
    a = lo + np.array(x) * (hi - lo)
    b = a.copy()
    for i in moved:
        b[i] = lo[i] + y[i] * (hi[i] - lo[i])
    per = coder_for(names, (3, 5), 5, "per_axis")
    fa, fb = set(per.indices(a).tolist()), set(per.indices(b).tolist())
    assert len(fa) == 71 and len(fa & fb) >= 1 + 10 * (7 - len(moved))


def test_the_readings_run_beside_the_presets(short_run):
    cfg, out, m = short_run
    assert cfg.readings == ["per_axis_tiles", "printed_trace_decay"]
    r = m["readings"]
    assert list(r) == ["joint tiles, gamma_lambda decay (this run)", "per_axis_tiles", "printed_trace_decay"]
    this = r["joint tiles, gamma_lambda decay (this run)"]
    assert this["online"]["W-Predictive ACRL"]["last_median"] == m["online"]["W-Predictive ACRL"]["last_median"]
    for name in ("per_axis_tiles", "printed_trace_decay"):
        assert sorted(r[name]["acrl_ranking_online"]) == sorted(ACRL)
        # the same users: Direct W-Reactive, which learns nothing and reads no prediction, is unchanged
        assert r[name]["online"]["Direct W-Reactive"]["last_mean"] == pytest.approx(
            this["online"]["Direct W-Reactive"]["last_mean"], rel=1e-12
        )
        # another reading, another learner: the ACRL results differ
        assert r[name]["online"]["W-Predictive ACRL"]["last_mean"] != this["online"]["W-Predictive ACRL"]["last_mean"]
    # the printed decay keeps the predictions' traces 1/0.97 longer: Direct W-Predictive (the prediction alone)
    # changes too; per-axis tiles change the predictions' features, so it changes there as well
    assert (
        r["printed_trace_decay"]["online"]["Direct W-Predictive"]["last_mean"]
        != this["online"]["Direct W-Predictive"]["last_mean"]
    )
    html = (out / "report.html").read_text()
    assert "readings side by side" in html and "per_axis_tiles" in html


def test_a_run_of_another_reading_saves_no_preset_checkpoints():
    from myolearn.experiments.pilarski2013_readings import acrl_learner_for, is_preset_reading, prediction_learners

    cfg = Config2013.quick(trace_decay="lambda")
    assert not is_preset_reading(cfg) and is_preset_reading(Config2013())
    coder, horde = prediction_learners(cfg)
    assert horde.trace_decay == "lambda" and coder.n_active == 17
    ac = acrl_learner_for(cfg, "W-Predictive ACRL", 0, cfg.alpha_sigma)
    assert ac.trace_decay == "lambda" and ac.tiles.n_active == 11
    per = cfg.with_updates(tiling="per_axis", trace_decay="gamma_lambda")
    assert prediction_learners(per)[0].n_active == 97 and prediction_learners(per)[1].trace_decay == "gamma_lambda"
    assert acrl_learner_for(per, "W-Predictive ACRL", 0, 0.5).tiles.n_active == 21
    with pytest.raises(ConfigError, match="readings"):
        Config2013.load({"readings": ["no such reading"]})
