"""Readings of the 2013 paper that could change its results: the tile coding and the trace decay.

The paper's tile coding is "two levels on each signal axis". Two readings:

* ``"joint"`` (today's, the live presets'): joint tilings of all the inputs
  at the two resolutions (ACRL N = 3 and 5 with 5 tilings each, m = 11;
  predictions N = 4 and 9 with 8 tilings each, m = 17), plus a bias unit;
* ``"per_axis"``: each input tiled alone at both resolutions, with the same
  tilings per resolution, plus the bias (ACRL: m = 2 x 5 x d + 1, 71 for
  the 7 inputs of Full-Reactive ACRL; predictions m = 2 x 8 x 6 + 1 = 97).

The printed pseudocode decays the traces by lambda alone (``e <- lambda e +
x``, lambda_p = 0.999 for the predictions); the replication decays them by
gamma lambda (standard TD(lambda), ``"gamma_lambda"``), and runs the printed
form as an ablation (``"lambda"``: the predictions' traces and the ACRL
learners' both).

:func:`prediction_learners` and :func:`acrl_learner_for` build the learners
of a :class:`~myolearn.experiments.pilarski2013.Config2013` under its
``tiling`` and ``trace_decay``: the live presets' own learners for the
presets' reading (``joint``, ``gamma_lambda``), otherwise the same
parameters with the reading's coder and decay (no live preset takes them).
:data:`READINGS` are the other readings a run makes beside its own, over the
same simulated users; :func:`reading_rows` is the report's table of them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ..features import TileCoder, Tiling
from ..learn import ActorCritic, Horde
from .presets.pilarski2013 import (
    ACRL,
    CONTROLLERS,
    PRED_INPUTS,
    RANGES,
    STATE,
    acrl_coder,
    acrl_learner,
    prediction_coder,
    prediction_horde,
)

__all__ = [
    "READINGS",
    "is_preset_reading",
    "coder_for",
    "prediction_learners",
    "acrl_learner_for",
    "reading_rows",
    "reading_summary",
    "acrl_ranking",
]

#: a reading run beside the run's own -> (the configuration's changes, what it is)
READINGS: dict[str, tuple[dict[str, str], str]] = {
    "per_axis_tiles": ({"tiling": "per_axis"}, "each input tiled alone at both resolutions, plus the bias"),
    "printed_trace_decay": (
        {"trace_decay": "lambda"},
        "traces decay by lambda alone (the printed pseudocode; lambda_p = 0.999)",
    ),
}


def is_preset_reading(cfg: Any) -> bool:
    """Whether ``cfg``'s reading is the live presets' (joint tilings, traces decaying by gamma lambda)."""
    return cfg.tiling == "joint" and cfg.trace_decay == "gamma_lambda"


def _ranges(names: Sequence[str]) -> list[tuple[float, float]]:
    return [RANGES[n.replace("P_", "") if n != "P_wrist" else "wrist"] for n in names]


def coder_for(names: Sequence[str], resolutions: Sequence[int], tilings: int, tiling: str) -> TileCoder:
    """The tile coder over the inputs ``names`` (their :data:`RANGES`): ``"joint"`` tilings of all the inputs
    at each resolution, or ``"per_axis"``: each input alone at each resolution; ``tilings`` offset tilings
    per grid, plus a bias unit."""
    d = len(names)
    if tiling == "joint":
        groups = [Tiling(tuple(range(d)), r, tilings) for r in resolutions]
    elif tiling == "per_axis":
        groups = [Tiling((i,), r, tilings) for i in range(d) for r in resolutions]
    else:
        raise ValueError(f"tiling must be 'joint' or 'per_axis', got {tiling!r}")
    return TileCoder(_ranges(names), groups)


def prediction_learners(cfg: Any) -> tuple[TileCoder, Horde]:
    """The prediction coder and the three GVFs (P_elbow, P_hand, P_wrist) under ``cfg``'s reading."""
    if is_preset_reading(cfg):
        coder = prediction_coder()
        return coder, prediction_horde(cfg, coder)
    coder = coder_for(PRED_INPUTS, (4, 9), 8, cfg.tiling)
    return coder, prediction_horde(cfg, coder, trace_decay=cfg.trace_decay)


def acrl_learner_for(cfg: Any, name: str, seed: int, sigma_frac: float) -> ActorCritic:
    """The ACRL learner of controller ``name`` under ``cfg``'s reading (the preset's parameters otherwise:
    :func:`~myolearn.experiments.presets.pilarski2013.acrl_learner`)."""
    if is_preset_reading(cfg):
        return acrl_learner(cfg, name, seed, sigma_frac)
    coder = acrl_coder(name) if cfg.tiling == "joint" else coder_for(STATE[name], (3, 5), 5, cfg.tiling)
    return acrl_learner(cfg, name, seed, sigma_frac, coder=coder, trace_decay=cfg.trace_decay)


def acrl_ranking(phase: dict[str, Any]) -> list[str]:
    """The ACRL methods, best first, by their median reward of the last steps (``phase``: a metrics phase)."""
    return sorted(ACRL, key=lambda a: -phase[a]["last_median"])


def reading_summary(m: dict[str, Any]) -> dict[str, Any]:
    """What the report keeps of a reading's metrics (:func:`~myolearn.experiments.pilarski2013.analyse`):
    per phase and controller the last steps' median, its CI, the first and the last steps' means; the ACRL
    rankings; the claims held."""
    keep = ("last_median", "last_ci95", "first_mean", "last_mean", "first20min_mean")
    return {
        **{p: {n: {k: m[p][n][k] for k in keep} for n in CONTROLLERS} for p in ("online", "offline")},
        "acrl_ranking_online": acrl_ranking(m["online"]),
        "acrl_ranking_offline": acrl_ranking(m["offline"]),
        "claims": [{"claim": c["claim"], "held": c["held"]} for c in m["claims"]],
    }


def reading_rows(readings: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """The report's table: per reading and controller, the online last steps' median reward (rad, the
    negated wrist error) with its CI, the online first and last steps' means, and the offline median."""
    rows = []
    for reading, r in readings.items():
        for n in CONTROLLERS:
            on = r["online"][n]
            rows.append(
                {
                    "reading": reading,
                    "controller": n,
                    "online last median (rad)": on["last_median"],
                    "95% CI": on["last_ci95"],
                    "online first -> last mean (rad)": [on["first_mean"], on["last_mean"]],
                    "offline last median (rad)": r["offline"][n]["last_median"],
                    "ACRL rank online": (r["acrl_ranking_online"].index(n) + 1) if n in ACRL else "",
                }
            )
    return rows
