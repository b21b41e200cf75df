"""The 2013 replication, short runs: what holds in a few minutes of learning, with margins."""

from __future__ import annotations

import json

import numpy as np
import pytest

from myolearn.cli import main
from myolearn.experiments.pilarski2013 import (
    ACRL,
    CONTROLLERS,
    Config2013,
    acrl_coder,
    lead_times,
    prediction_coder,
    run_2013,
)


def test_tile_codings_are_the_papers():
    """ACRL: N = 3 and 5 with 5 tilings each, predictions: N = 4 and 9 with 8 tilings each, plus a bias."""
    assert prediction_coder().n_active == 17
    assert prediction_coder().n_features == 8 * 4**6 + 8 * 9**6 + 1
    for name in ACRL:
        c = acrl_coder(name)
        assert c.n_active == 11 and c.n_features == 5 * 3**c.n_inputs + 5 * 5**c.n_inputs + 1


def test_protocol_numbers():
    cfg = Config2013()
    assert round(cfg.prelearning_min * 60 * cfg.rate) == 3060 and round(cfg.learning_min * 60 * cfg.rate) == 37800
    assert (cfg.alpha_v, cfg.alpha_mu, cfg.gamma, cfg.lambda_w, cfg.lambda_v) == (0.1, 0.005, 0.96, 0.3, 0.7)
    assert (cfg.alpha_sigma_online, cfg.alpha_sigma_offline, cfg.sigma_min, cfg.hold_steps) == (0.5, 0.25, 0.01, 3)
    assert (cfg.lambda_p, cfg.gamma_p, cfg.alpha_p, cfg.trials, cfg.offline_passes) == (0.999, 0.97, 0.3, 4, 2.5)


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
    assert len(claims) == 5 and all({"claim", "held", "values"} <= set(c) for c in claims)


@pytest.mark.slow
def test_config_reruns_identically(tmp_path):
    first = tmp_path / "a"
    assert main(["replicate", "pilarski2013", "--quick", "--trials", "1", "--out", str(first), "--no-progress"]) == 0
    again = tmp_path / "b"
    assert main(["replicate", "pilarski2013", "--config", str(first / "config.json"), "--out", str(again),
                 "--no-progress"]) == 0
    a = json.loads((first / "metrics.json").read_text())
    b = json.loads((again / "metrics.json").read_text())
    for n in CONTROLLERS:
        assert a["online"][n]["curve_mean"] == b["online"][n]["curve_mean"]
    html = (first / "report.html").read_text()
    assert "data:image/png;base64" in html and "Fidelity notes" in html and "claims" in html
