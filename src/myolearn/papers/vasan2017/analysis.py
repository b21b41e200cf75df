"""The Vasan replication's analysis (:func:`analyse`): per joint the test's error with and without vision, when
the predictions became accurate, and the claims (:func:`claims_vasan`).

Errors are RMSEs of the normalised predictions ``P (1 - gamma)`` in rad (the
hand: its open fraction), against the true discounted return ``G (1 - gamma)``
computed from the recorded targets (the last 5 time scales of each test
excluded, where the recorded future is too short) and against the target
itself; times in min of demonstration.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ...claims import Claim
from ...learn import discounted_returns
from .demonstrator import DEMO_JOINTS, OBJECT_NAMES

if TYPE_CHECKING:
    from .replication import Vasan2017Config

__all__ = [
    "analyse",
    "joint_errors",
    "minutes_to_accurate",
    "claims_vasan",
    "other_encoding",
    "KEYS",
]

#: the learners compared, as a trial's results name them: with vision, without, with the other encoding
KEYS = ("vision", "no_vision", "vision_other")


def other_encoding(cfg: Vasan2017Config) -> str:
    """The ``vision_encoding`` the run does not use (its row in the report)."""
    return "context" if cfg.vision_encoding == "continuous" else "continuous"


def _horizon(cfg: Vasan2017Config) -> int:
    """Steps at the end of a recording whose return is cut short: 5 time scales, ``5 / (1 - gamma)``."""
    return int(5 / (1 - cfg.gamma))


def joint_errors(cfg: Vasan2017Config, results: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per joint and learner (:data:`KEYS`) the test's RMSE against the return, against the target and with the
    weights frozen (mean over trials); the ratio with / without vision; the other encoding's ratio to this one's;
    and the RMSE of a constant prediction (the test return's mean), what anticipating must beat."""
    out = {}
    for j, name in enumerate(DEMO_JOINTS):
        row = {}
        for key in KEYS:
            rr, rt, rf = [], [], []
            for r in results:
                G = discounted_returns(r["test"][name], cfg.gamma) * (1 - cfg.gamma)
                keep = slice(0, len(G) - _horizon(cfg))  # drop the last 5 time scales: G is cut there
                P = r[key]["test"][:, j]
                rr.append(np.sqrt(np.mean((P[keep] - G[keep]) ** 2)))
                rt.append(np.sqrt(np.mean((P - r["test"][name]) ** 2)))
                rf.append(np.sqrt(np.mean((r[key]["frozen"][keep, j] - G[keep]) ** 2)))
            row[key] = {
                "rmse_vs_return": float(np.mean(rr)),
                "rmse_vs_target": float(np.mean(rt)),
                "frozen_rmse_vs_return": float(np.mean(rf)),
            }
        row["ratio"] = row["vision"]["rmse_vs_return"] / row["no_vision"]["rmse_vs_return"]
        row["encoding_ratio"] = row["vision_other"]["rmse_vs_return"] / row["vision"]["rmse_vs_return"]
        consts = []
        for r in results:
            G = discounted_returns(r["test"][name], cfg.gamma) * (1 - cfg.gamma)
            G = G[: len(G) - _horizon(cfg)]
            consts.append(np.sqrt(np.mean((G - G.mean()) ** 2)))
        row["constant_rmse"] = float(np.mean(consts))
        out[name] = row
    return out


def minutes_to_accurate(cfg: Vasan2017Config, first: dict[str, Any]) -> dict[str, Any]:
    """When the vision predictions of the first trial (``first``) became accurate, per object block of the first
    training pass (so the check covers all three objects, not the first block alone): minutes from the block's
    start until the 1-min RMSE against the true return first comes within 1.5x that of the block's last minute
    (``per_object``; None for a block shorter than a minute), and the slowest (``all_objects``; None if any is)."""
    n_tr = len(first["train"]["hand"])
    G_tr = np.stack([discounted_returns(first["train"][n], cfg.gamma) * (1 - cfg.gamma) for n in DEMO_JOINTS], axis=1)
    err = np.sqrt(((first["vision"]["train"][:n_tr] - G_tr[:n_tr]) ** 2).mean(axis=1))
    win = int(60 * cfg.rate)
    per_object: dict[str, float | None] = {}
    for k, name in OBJECT_NAMES.items():
        rows = np.flatnonzero(first["train"]["object"] == k)
        e = err[rows[0] : rows[-1] + 1] if len(rows) else err[:0]
        roll = np.array([e[i : i + win].mean() for i in range(0, len(e) - win + 1, win)])
        per_object[name] = float(np.flatnonzero(roll <= 1.5 * roll[-1])[0] + 1) if len(roll) else None
    t_acc = None if None in per_object.values() else max(per_object.values())
    return {"per_object": per_object, "all_objects": t_acc}


def analyse(cfg: Vasan2017Config, results: list[dict[str, Any]]) -> dict[str, Any]:
    """The metrics: per joint the errors (:func:`joint_errors`), the camera's class accuracy per trial, the
    minutes to accurate predictions (:func:`minutes_to_accurate`) and the claims (:func:`claims_vasan`)."""
    metrics: dict[str, Any] = {
        "joints": joint_errors(cfg, results),
        "class_accuracy": [r["class_accuracy"] for r in results],
    }
    metrics["minutes_to_accurate"] = minutes_to_accurate(cfg, results[0])
    metrics["claims"] = claims_vasan(cfg, metrics)
    return metrics


# ---------------------------------------------------------------------------- the claims
def claims_vasan(cfg: Vasan2017Config, metrics: dict[str, Any]) -> list[Claim]:
    """The claims, in the report's order, from :func:`analyse`'s ``"joints"`` and ``"minutes_to_accurate"``."""
    return [
        _accurate_claim(cfg, metrics["minutes_to_accurate"]),
        _anticipates_claim(metrics["joints"]),
        _vision_claim(metrics["joints"]),
        _encoding_claim(cfg, metrics["joints"]),
    ]


def _accurate_claim(cfg: Vasan2017Config, acc: dict[str, Any]) -> Claim:
    """Accurate after about 5-6 min: every object's block within 7 min (``acc``: :func:`minutes_to_accurate`)."""
    t_acc = acc["all_objects"]
    return Claim(
        claim="accurate predictions after about 5-6 min of real-time sampling and learning, for each of the "
        "three objects",
        held=t_acc is not None and t_acc <= 7.0,
        values={
            "here": acc["per_object"],
            "paper": "5-6 min",
            "threshold": "every object's block: <= 7 min until "
            "the 1-min RMSE vs the true return is within 1.5x its last minute's",
            "training_minutes_per_object": cfg.train_min,
        },
    )


def _anticipates_claim(js: dict[str, Any]) -> Claim:
    """Anticipates: each joint's RMSE with vision below a constant prediction's (``js``: :func:`joint_errors`)."""
    return Claim(
        claim="the system anticipates the joint trajectories for all three objects: each joint's test "
        "prediction is closer to the true return than a constant (the mean) is",
        held=all(js[n]["vision"]["rmse_vs_return"] < js[n]["constant_rmse"] for n in DEMO_JOINTS),
        values={
            "here": {n: [js[n]["vision"]["rmse_vs_return"], js[n]["constant_rmse"]] for n in DEMO_JOINTS},
            "paper": "successfully anticipate the joint trajectories for all three objects (Fig. 4)",
            "threshold": "RMSE (with vision) < the RMSE of the test return's mean",
        },
    )


def _vision_claim(js: dict[str, Any]) -> Claim:
    """The project's comparison: with vision at least 20 % below without, every joint."""
    ratios = {n: js[n]["ratio"] for n in DEMO_JOINTS}
    return Claim(
        claim="(this project's comparison, not the paper's) vision context lets the GVFs tell apart "
        "synergies with the same EMG: prediction error with vision at least 20 % below the "
        "no-vision GVFs' for every joint",
        held=all(v < 0.8 for v in ratios.values()),
        values={
            "here": ratios,
            "paper": "(not in the paper: it reports no run without vision)",
            "threshold": "RMSE ratio with / without vision < 0.8",
        },
    )


def _encoding_claim(cfg: Vasan2017Config, js: dict[str, Any]) -> Claim:
    """The project's check: the two vision encodings within 5 % of each other, every joint."""
    other = other_encoding(cfg)
    return Claim(
        claim="(this project's check) the object class tiled as one of the paper's four continuous "
        "signals or as a per-class context input gives the same test error within 5 % on every joint (at "
        "N = 10 both partition the inputs alike; only the hash collisions differ)",
        held=all(abs(js[n]["encoding_ratio"] - 1) < 0.05 for n in DEMO_JOINTS),
        values={
            "here": {
                n: {
                    cfg.vision_encoding: js[n]["vision"]["rmse_vs_return"],
                    other: js[n]["vision_other"]["rmse_vs_return"],
                }
                for n in DEMO_JOINTS
            },
            "paper": "'4 continuous signals were provided to the tile coder', the class among them",
            "threshold": f"|RMSE ({other}) / RMSE ({cfg.vision_encoding}) - 1| < 0.05, with vision",
        },
    )
