"""The Vasan and Pilarski replication, a short run: vision separates the synergies."""

from __future__ import annotations

import json

import numpy as np
import pytest

from myolearn.experiments.vasan2017 import ConfigVasan, _coder, run_vasan, true_returns


def test_papers_configuration():
    cfg = ConfigVasan()
    c = _coder(cfg)
    assert c.n_active == 33 and c.n_features == 8193  # 32 tilings hashed into 8192, plus the bias
    assert (cfg.gamma, cfg.lambda_, cfg.alpha, cfg.passes) == (0.99, 0.7, 0.1, 2)
    assert 1 / (1 - cfg.gamma) / cfg.rate == pytest.approx(1.0)  # the paper's 1 s time scale


def test_true_returns_by_hand():
    c = np.array([0.0, 1.0, 2.0, 3.0])
    G = true_returns(c, 0.5)
    assert G[2] == pytest.approx(3.0) and G[1] == pytest.approx(2 + 0.5 * 3) and G[0] == pytest.approx(1 + 0.5 * 3.5)


@pytest.mark.slow
def test_vision_separates_synergies(tmp_path):
    m = run_vasan(ConfigVasan.quick(), tmp_path / "run", progress=False, echo=lambda s: None)
    j = m["joints"]
    assert np.mean(m["class_accuracy"]) > 0.95
    assert j["wrist_rotation"]["ratio"] < 0.7 and j["wrist_flexion"]["ratio"] < 0.7
    assert np.mean([v["ratio"] for v in j.values()]) < 0.75
    for v in j.values():  # also against the raw target, and with frozen weights
        assert v["vision"]["rmse_vs_target"] < v["no_vision"]["rmse_vs_target"]
        assert v["vision"]["frozen_rmse_vs_return"] < v["no_vision"]["frozen_rmse_vs_return"]
    saved = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert {c["claim"][:20] for c in saved["claims"]} and all("held" in c for c in saved["claims"])
    for name in ("predictions_wrist_rotation", "predictions_wrist_flexion", "predictions_hand"):
        assert (tmp_path / "run" / f"{name}.png").exists()
