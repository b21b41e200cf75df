"""The 2013 replication's analysis: per controller the online and offline learning curves, the last steps'
medians with their notch confidence intervals (over the pooled steps) and their t intervals over trials, the
anticipation leads, the test of the ACRL methods' difference over trials, and the metrics with the claims
(:func:`analyse`; the claims themselves: :mod:`~myolearn.papers.pilarski2013.claims`).

Two kinds of confidence interval, side by side. ``last_ci95`` is the box
plot's notch (1.57 IQR / sqrt(n)) over the last steps of every trial pooled,
as the paper's Fig. 3b draws it; its n counts 3000 autocorrelated steps a
trial as if independent, so it is far too narrow. ``trials_ci95`` is over
trials: each trial's (online) or log's (offline) median of its last steps is
one value, and the interval is Student's t for their mean,
``mean +- t(0.975, n - 1) s / sqrt(n)`` (s: the sample standard deviation
over the n trials; None below 2 trials). t, not a bootstrap: with the
paper's n = 4 a percentile bootstrap has only 35 distinct resamples' means
and under-covers.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .claims import claims_2013
from .system import ACRL, CONTROLLERS

if TYPE_CHECKING:
    from .replication import Pilarski2013Config

__all__ = [
    "analyse",
    "controller_stats",
    "anticipation_leads",
    "prelearning_stats",
    "minutes_to_viable",
    "end_sigmas",
    "protocol_steps",
    "lead_times",
    "notch_ci",
    "trial_ci",
    "acrl_difference",
    "summary_rows",
    "kept_for_analysis",
    "ALPHA",
    "LEAD_MIN",
]

#: the significance level of the test of the ACRL methods' difference over trials
ALPHA = 0.05
#: min, the last part of learning whose target changes give the anticipation leads
LEAD_MIN = 5.0


def _bins(r: np.ndarray, k: int) -> np.ndarray:
    n = len(r) // k
    return r[: n * k].reshape(n, k).mean(axis=1)


def notch_ci(x: np.ndarray) -> tuple[float, float, float]:
    """Median and its 95 % confidence interval as box-plot notches draw it (1.57 IQR / sqrt(n))."""
    q1, med, q3 = np.percentile(x, [25, 50, 75])
    h = 1.57 * (q3 - q1) / np.sqrt(len(x))
    return float(med), float(med - h), float(med + h)


def trial_ci(x: np.ndarray, level: float = 0.95) -> tuple[float, float | None, float | None]:
    """The mean of ``x`` (one value a trial) and its Student's t confidence interval at ``level``:
    ``mean +- t((1 + level) / 2, n - 1) s / sqrt(n)``, s with n - 1 degrees of freedom; (mean, None, None)
    for fewer than 2 values."""
    from scipy import stats

    x = np.asarray(x, dtype=float)
    m = float(x.mean())
    if len(x) < 2:
        return m, None, None
    h = float(stats.t.ppf(0.5 + level / 2, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x)))
    return m, m - h, m + h


def acrl_difference(medians: dict[str, np.ndarray], paired: bool, alpha: float = ALPHA) -> dict[str, Any]:
    """Whether the methods' per-trial values (``medians``: method -> one value a trial) differ: Friedman's
    test when ``paired`` (trial k of every method ran on one user: trials are blocks), else Kruskal-Wallis (each
    trial its own user: independent samples); both rank tests, their chi-square p value
    (:func:`scipy.stats.friedmanchisquare`, :func:`scipy.stats.kruskal`). Gives the ``test``, ``statistic``,
    ``p``, ``alpha``, ``n`` (values per method) and ``significant`` (p < alpha); with fewer than 2 values a
    method there is no test (statistic, p and significant None), and values all equal (no ranking) give
    statistic 0 and p 1."""
    from scipy import stats

    groups = [np.asarray(v, dtype=float) for v in medians.values()]
    n = min(len(g) for g in groups)
    test = "Friedman chi-square (trials as blocks)" if paired else "Kruskal-Wallis H"
    out: dict[str, Any] = {"test": test, "alpha": alpha, "n": n, "statistic": None, "p": None, "significant": None}
    if n < 2:
        return out
    data = np.stack(groups) if paired else np.concatenate(groups)
    flat = np.all(np.ptp(data, axis=0) == 0) if paired else np.ptp(data) == 0
    if flat:
        stat, p = 0.0, 1.0
    elif paired:
        stat, p = stats.friedmanchisquare(*groups)
    else:
        stat, p = stats.kruskal(*groups)
    out.update(statistic=float(stat), p=float(p), significant=bool(p < alpha))
    return out


def kept_for_analysis(res: dict[str, dict[str, Any]], full: bool, keep: int) -> dict[str, dict[str, Any]]:
    """What :func:`analyse` and the figures read of a result (of
    :func:`~myolearn.papers.pilarski2013.simulate.run_controllers`, in place): no command or learner; unless
    ``full``, no prediction and the wrist and its target over the last ``keep`` steps only (the anticipation's
    window: :data:`LEAD_MIN`)."""
    for r in res.values():
        for key in ("command", "learner", *(() if full else ("prediction",))):
            r.pop(key, None)
        if not full:
            r["theta"], r["target"] = r["theta"][-keep:].copy(), r["target"][-keep:].copy()
    return res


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


def controller_stats(cfg: Pilarski2013Config, runs: list[dict], name: str, n_pre: int) -> dict[str, Any]:
    """Controller ``name``'s statistics over ``runs`` (the online trials or the offline logs), its reward per
    step (rad) counted from the end of pre-learning (``n_pre`` steps): the learning curve (``bin_steps`` bins,
    mean and SD over runs), the last steps' pooled median and notch CI (:func:`notch_ci`), each run's median
    and the t CI over runs (:func:`trial_ci`), the first and last steps' and the first 20 min's means, the
    median anticipation lead (s, :func:`anticipation_leads`) and how many runs diverged."""
    k, last = cfg.bin_steps, cfg.last_steps
    rw = np.stack([r[name]["reward"][n_pre:] for r in runs])
    curve = np.stack([_bins(x, k) for x in rw])
    pooled_last = rw[:, -last:].ravel()
    med, lo, hi = notch_ci(pooled_last)
    per_trial = np.median(rw[:, -last:], axis=1)
    t_mean, t_lo, t_hi = trial_ci(per_trial)
    leads = anticipation_leads(cfg, runs, name)
    return {
        "curve_mean": curve.mean(axis=0).tolist(),
        "curve_std": curve.std(axis=0).tolist(),
        "last_median": med,
        "last_ci95": [lo, hi],
        "trial_medians": per_trial.tolist(),
        "trials_mean": t_mean,
        "trials_ci95": None if t_lo is None else [t_lo, t_hi],
        "last_mean": float(pooled_last.mean()),
        "first_mean": float(rw[:, :last].mean()),
        "first20min_mean": float(rw[:, : int(20 * 60 * cfg.rate)].mean()),
        "lead_s_median": float(np.median(leads)) if len(leads) else None,
        "lead_events": int(len(leads)),
        "diverged": sum("diverged_at" in r[name] for r in runs),
    }


def anticipation_leads(cfg: Pilarski2013Config, runs: list[dict], name: str) -> np.ndarray:
    """Controller ``name``'s leads (s, :func:`lead_times`) over the last :data:`LEAD_MIN` min of each of
    ``runs``, pooled."""
    keep = int(LEAD_MIN * 60 * cfg.rate)
    return np.concatenate([lead_times(r[name]["theta"][-keep:], r[name]["target"][-keep:], cfg.rate) for r in runs])


def prelearning_stats(online: list[dict], n_pre: int) -> dict[str, float]:
    """Direct W-Reactive's reward per step (rad) in pre-learning, pooled over the online trials: the median and
    its notch CI (:func:`notch_ci`), and the mean."""
    pre = np.concatenate([r["Direct W-Reactive"]["reward"][:n_pre] for r in online])
    out = dict(zip(("median", "ci_low", "ci_high"), notch_ci(pre), strict=True))
    out["mean"] = float(pre.mean())
    return out


def minutes_to_viable(cfg: Pilarski2013Config, online: list[dict]) -> float | None:
    """When Direct W-Predictive's policy became viable, in min from the start of learning (the predictions
    learn from the first step of pre-learning); None if never.

    The error of the goal it steers to, ``|P_w* (1 - gamma_p) - target|`` (rad, mean over the online trials),
    averaged over 1000 steps (33 s at 30 Hz): viable at the end of the first such window within 1.5 times the
    error's mean over the last ``last_steps`` steps."""
    err = np.mean(
        [np.abs(r["Direct W-Predictive"]["prediction"] - r["Direct W-Predictive"]["target"]) for r in online], axis=0
    )
    win = min(1000, len(err))
    run_mean = np.convolve(err, np.ones(win) / win, mode="valid")
    ok = np.flatnonzero(run_mean <= 1.5 * err[-cfg.last_steps :].mean())
    return None if len(ok) == 0 else float((ok[0] + win) / cfg.rate / 60)  # the end of the first such window


def end_sigmas(online: list[dict]) -> dict[str, float]:
    """Each ACRL actor's exploration sigma (rad/s) at the end of online learning, the mean over trials."""
    return {a: float(np.mean([r[a]["sigma_end"][0] for r in online])) for a in ACRL}


def protocol_steps(cfg: Pilarski2013Config, n_pre: int, n_logs: int) -> dict[str, Any]:
    """The protocol as run: the steps of pre-learning and learning, the rate (Hz), the trials and users, the
    offline logs (``n_logs``) and their steps."""
    n_learn = int(round(cfg.learning_min * 60 * cfg.rate))
    return {
        "steps_prelearning": n_pre,
        "steps_learning": n_learn,
        "rate_hz": cfg.rate,
        "trials": cfg.trials,
        "users": cfg.users,
        "offline_logs": n_logs,
        "offline_steps": int(round(cfg.offline_passes * n_learn)),
    }


def analyse(cfg: Pilarski2013Config, online: list[dict], offline: list[dict], n_pre: int) -> dict[str, Any]:
    """The metrics: per phase and controller its statistics (:func:`controller_stats`), pre-learning's
    (:func:`prelearning_stats`), the paper's claims (:func:`~myolearn.papers.pilarski2013.claims.claims_2013`)
    and the protocol's steps (:func:`protocol_steps`)."""
    m: dict[str, Any] = {
        phase: {name: controller_stats(cfg, runs, name, n_pre) for name in CONTROLLERS}
        for phase, runs in (("online", online), ("offline", offline))
    }
    m["prelearning_reactive"] = prelearning_stats(online, n_pre)
    test = acrl_difference({a: np.array(m["online"][a]["trial_medians"]) for a in ACRL}, paired=cfg.users == "paired")
    m["claims"] = claims_2013(cfg, m, n_pre, minutes_to_viable(cfg, online), test, end_sigmas(online))
    m["protocol"] = protocol_steps(cfg, n_pre, len(offline))
    return m


def summary_rows(m: dict[str, Any]) -> list[dict[str, Any]]:
    """The report's summary table (``m``: :func:`analyse`'s metrics): per controller the last steps' median
    reward online (rad) with its notch CI over the pooled steps, the mean of the trials' medians with its t CI
    over trials, the same offline over the logs, and the anticipation lead (s)."""
    on, off = m["online"], m["offline"]
    n_on, n_off = len(on[CONTROLLERS[0]]["trial_medians"]), len(off[CONTROLLERS[0]]["trial_medians"])
    return [
        {
            "controller": n,
            "online median (pooled steps)": on[n]["last_median"],
            "notch 95% CI (steps)": on[n]["last_ci95"],
            f"online mean of {n_on} trials' medians": on[n]["trials_mean"],
            "t 95% CI (trials)": on[n]["trials_ci95"],
            "offline median (pooled steps)": off[n]["last_median"],
            f"offline mean of {n_off} logs' medians": off[n]["trials_mean"],
            "t 95% CI (logs)": off[n]["trials_ci95"],
            "anticipation lead (s)": on[n]["lead_s_median"],
        }
        for n in CONTROLLERS
    ]
