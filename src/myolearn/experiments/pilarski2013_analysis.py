"""The 2013 replication's analysis: per controller the online and offline learning curves, the last steps'
medians with their notch confidence intervals, the anticipation leads and the claims (:func:`analyse`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .presets.pilarski2013 import ACRL, CONTROLLERS

if TYPE_CHECKING:
    from .pilarski2013 import Config2013

__all__ = ["analyse", "lead_times", "notch_ci"]


def _bins(r: np.ndarray, k: int) -> np.ndarray:
    n = len(r) // k
    return r[: n * k].reshape(n, k).mean(axis=1)


def notch_ci(x: np.ndarray) -> tuple[float, float, float]:
    """Median and its 95 % confidence interval as box-plot notches draw it (1.57 IQR / sqrt(n))."""
    q1, med, q3 = np.percentile(x, [25, 50, 75])
    h = 1.57 * (q3 - q1) / np.sqrt(len(x))
    return float(med), float(med - h), float(med + h)


def lead_times(
    theta: np.ndarray, target: np.ndarray, rate: float, window_s: float = 2.0, move: float = 0.05
) -> np.ndarray:
    """Anticipation per target change, in s (positive: the wrist moved first).

    For each change of the target (with no other change in the ``window_s``
    before it), the onset is the start of the wrist's final approach: from
    then until ``window_s`` after the change it stays more than ``move`` rad
    past where it was ``window_s`` before the change, towards the new target.
    Changes the wrist does not follow for good within the window are skipped.
    """
    w = int(window_s * rate)
    changes = np.flatnonzero(np.abs(np.diff(target)) > 0.1) + 1
    out = []
    for c in changes:
        if c - w < 0 or c + w >= len(theta):
            continue
        if np.any(np.abs(np.diff(target[c - w : c])) > 0.1):  # another change in the window
            continue
        d = np.sign(target[c] - target[c - 1])
        above = (theta[c - w : c + w] - theta[c - w]) * d > move
        if not above[-1]:
            continue
        below = np.flatnonzero(~above)
        onset = 0 if len(below) == 0 else below[-1] + 1
        out.append((w - onset) / rate)
    return np.array(out)


def analyse(cfg: Config2013, online: list[dict], offline: list[dict], n_pre: int) -> dict[str, Any]:
    """Learning curves, final-period statistics, anticipation, the paper's claims and the protocol's steps."""
    k, last = cfg.bin_steps, cfg.last_steps
    m: dict[str, Any] = {"online": {}, "offline": {}}
    for phase, runs in (("online", online), ("offline", offline)):
        for name in CONTROLLERS:
            rw = np.stack([r[name]["reward"][n_pre:] for r in runs])
            curve = np.stack([_bins(x, k) for x in rw])
            pooled_last = rw[:, -last:].ravel()
            med, lo, hi = notch_ci(pooled_last)
            leads = np.concatenate(
                [
                    lead_times(
                        r[name]["theta"][-int(5 * 60 * cfg.rate) :],
                        r[name]["target"][-int(5 * 60 * cfg.rate) :],
                        cfg.rate,
                    )
                    for r in runs
                ]
            )
            m[phase][name] = {
                "curve_mean": curve.mean(axis=0).tolist(),
                "curve_std": curve.std(axis=0).tolist(),
                "last_median": med,
                "last_ci95": [lo, hi],
                "last_mean": float(pooled_last.mean()),
                "first_mean": float(rw[:, :last].mean()),
                "first20min_mean": float(rw[:, : int(20 * 60 * cfg.rate)].mean()),
                "lead_s_median": float(np.median(leads)) if len(leads) else None,
                "lead_events": int(len(leads)),
            }
    pre = np.concatenate([r["Direct W-Reactive"]["reward"][:n_pre] for r in online])
    m["prelearning_reactive"] = dict(zip(("median", "ci_low", "ci_high"), notch_ci(pre), strict=True))
    m["prelearning_reactive"]["mean"] = float(pre.mean())
    # viable: the prediction Direct W-Predictive steers by, |P_w* (1 - gamma_p) - target| averaged over 1000 steps
    # (33 s), first within 1.5 times its mean over the last steps; minutes from the start of learning (the
    # predictions learn from the first step of pre-learning) and from the start of the learning phase
    err = np.mean(
        [np.abs(r["Direct W-Predictive"]["prediction"] - r["Direct W-Predictive"]["target"]) for r in online], axis=0
    )
    win = min(1000, len(err))
    run_mean = np.convolve(err, np.ones(win) / win, mode="valid")
    ok = np.flatnonzero(run_mean <= 1.5 * err[-last:].mean())
    t_viable = None if len(ok) == 0 else float((ok[0] + win) / cfg.rate / 60)  # the end of the first such window
    on, off = m["online"], m["offline"]
    dp, dr = on["Direct W-Predictive"], on["Direct W-Reactive"]
    sigmas = {a: float(np.mean([r[a]["sigma_end"][0] for r in online])) for a in ACRL}
    claims = [
        {
            "claim": "Direct W-Predictive learns a viable policy in about 2.5 min (from the start of learning)",
            "held": t_viable is not None and t_viable <= 3.0,
            "values": {
                "here": {
                    "minutes_from_start": t_viable,
                    "minutes_into_learning_phase": None if t_viable is None else t_viable - n_pre / cfg.rate / 60,
                },
                "paper": "~2.5 min",
                "threshold": "<= 3.0 min",
                "viable_means": "the 33 s mean |prediction - target| of the wrist within 1.5x its mean over the "
                f"last {last} steps; minutes from the first step of pre-learning",
            },
        },
        {
            "claim": f"Direct W-Predictive earns more reward than every ACRL method (last {last} steps)",
            "held": all(dp["last_median"] > on[a]["last_median"] for a in ACRL),
            "values": {
                "here": {n: on[n]["last_median"] for n in ("Direct W-Predictive", *ACRL)},
                "paper": "more reward in all cases than ACRL (Fig. 3)",
                "threshold": "median reward greater",
            },
        },
        {
            "claim": "Direct W-Predictive keeps improving over learning and approaches Direct W-Reactive",
            "held": dp["last_mean"] > dp["first_mean"]
            and dr["last_mean"] - dp["last_mean"] < dr["first_mean"] - dp["first_mean"],
            "values": {
                "here": {
                    "first": dp["first_mean"],
                    "last": dp["last_mean"],
                    "gap_to_reactive_first": dr["first_mean"] - dp["first_mean"],
                    "gap_to_reactive_last": dr["last_mean"] - dp["last_mean"],
                },
                "paper": "continued performance increases; compared favourably to Direct W-Reactive",
                "threshold": f"mean reward of the last {last} learning steps > the first's, and the gap to "
                "Direct W-Reactive smaller",
            },
        },
        {
            "claim": "the ACRL methods improve over learning",
            "held": all(on[a]["last_mean"] > on[a]["first_mean"] for a in ACRL),
            "values": {
                "here": {a: {"first": on[a]["first_mean"], "last": on[a]["last_mean"]} for a in ACRL},
                "paper": "slowly converging toward policies that produce lower error (Fig. 3a)",
                "threshold": f"mean reward of the last {last} learning steps > the first's",
            },
        },
        {
            "claim": "offline, W-Predictive ACRL learns fastest of the ACRL methods",
            "held": off["W-Predictive ACRL"]["first20min_mean"] > max(off[a]["first20min_mean"] for a in ACRL[:2]),
            "values": {
                "here": {a: off[a]["first20min_mean"] for a in ACRL},
                "paper": "a statistically significant increase in learning speed (Fig. 4a)",
                "threshold": "the highest mean reward over the first 20 min offline",
            },
        },
        {
            "claim": "offline, after the passes the ACRL methods converged to tightly track the target",
            "held": all(-off[a]["last_median"] <= 0.1 for a in ACRL),
            "values": {
                "here": {a: -off[a]["last_median"] for a in ACRL},
                "paper": "after 2.5 passes",
                "threshold": f"median |wrist error| of the last {last} offline steps <= 0.1 rad",
            },
        },
        {
            "claim": "the ACRL actors still explore late in online learning (sigma >= 0.3)",
            "held": all(v >= 0.3 for v in sigmas.values()),
            "values": {
                "here": sigmas,
                "paper": ">= 0.3 at 17 min",
                "threshold": "sigma >= 0.3 rad/s at the end of "
                "online learning (the last step's state, mean over trials)",
            },
        },
        {
            "claim": "the predictive controllers start moving before the target changes, the reactive one after",
            "held": (dp["lead_s_median"] or -1) > 0 > (dr["lead_s_median"] or 1),
            "values": {
                "here": {n: on[n]["lead_s_median"] for n in CONTROLLERS},
                "paper": "consistently started wrist motion before the target changed (Fig. 6)",
                "threshold": "median lead > 0 s (predictive), < 0 s (reactive)",
            },
        },
    ]
    m["claims"] = claims
    n_learn = int(round(cfg.learning_min * 60 * cfg.rate))
    m["protocol"] = {
        "steps_prelearning": n_pre,
        "steps_learning": n_learn,
        "rate_hz": cfg.rate,
        "trials": cfg.trials,
        "offline_steps": int(round(cfg.offline_passes * n_learn)),
    }
    return m
