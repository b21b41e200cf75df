"""Pilarski, Dick and Sutton 2013: real-time prediction learning feeding five wrist controllers.

At 30 Hz, 1.7 min of pre-learning under Direct W-Reactive, then 21 min of
learning, per trial (the paper: 4), then the offline study (2.5 passes
through each learning phase). Each trial simulates the closed-loop user once
(:func:`user_stream`), learns the three predictions over it
(:func:`predictions`) and runs the five controllers through it
(:func:`run_controllers`, the compiled wrist loop): a paired comparison.
:func:`analyse` gives the metrics and the claims. The tile coders and
learners are the live presets' (:mod:`myolearn.experiments.presets.pilarski2013`);
each controller's learners are saved as its preset's checkpoint
(``checkpoints/w-predictive-acrl.npz``, ``...-offline.npz``, ``...-trial2.npz``).

The protocol, the readings of the paper and the checkpoints are documented
in ``docs/replications/pilarski2013.md``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import Field, ValidationInfo, field_validator, model_validator
from pydantic_core import PydanticCustomError

from ..control import WristTarget
from ..control.envs import WristEnv
from ..control.subject import SplicedEMG
from ..control.wrist import WristActuator, run_wrist
from ..learn import Horde
from .driver import Replication, ReplicationConfig, Run
from .presets.pilarski2013 import (
    ACRL,
    CONTROLLER_SLUGS,
    CONTROLLERS,
    PRED_INPUTS,
    RANGES,
    STATE,
    ACRL2013Params,
    Prediction2013Params,
    acrl_coder,
    acrl_learner,
    prediction_coder,
    prediction_horde,
)

__all__ = ["Config2013", "Pilarski2013", "REPLICATION", "CONTROLLERS", "ACRL", "run_2013", "user_stream",
           "predictions", "run_controllers", "analyse", "lead_times", "acrl_coder", "prediction_coder"]


class Config2013(ACRL2013Params, Prediction2013Params, ReplicationConfig):
    """Everything a 2013 run depends on (written to ``config.json``; ``load_config(Config2013, path)`` reads it).

    The learners' parameters are the live presets' models:
    :class:`~myolearn.experiments.presets.pilarski2013.Prediction2013Params`
    (``lambda_p``, ``gamma_p``, ``alpha_p``) and
    :class:`~myolearn.experiments.presets.pilarski2013.ACRL2013Params`
    (``alpha_v``, ``alpha_mu``, ``alpha_sigma`` -- the online fraction --,
    ``gamma``, ``lambda_w``, ``lambda_v``, ``sigma_min``, ``hold_steps``,
    ``direct_gain``, ``v_max``). A ``config.json`` of an earlier version
    (``alpha_sigma_online``, an empty ``extra``) still loads.
    """

    experiment: Literal["pilarski2013"] = "pilarski2013"
    trials: int = Field(4, ge=1, description="online trials (the paper: 4), each a new simulated session")
    seed: int = Field(0, ge=0)
    rate: float = Field(30.0, ge=1.0, le=1000.0, description="Hz, the protocol's step rate (the paper: 30)")
    prelearning_min: float = Field(1.7, gt=0, description="min under Direct W-Reactive first (the paper: 1.7)")
    learning_min: float = Field(21.0, ge=1.0, description="min of learning (the paper: 21)")
    offline_passes: float = Field(2.5, gt=0, description="passes through each learning phase offline (the paper: "
                                                         "2.5)")
    emg: Literal["synthetic", "spliced"] = Field("synthetic", description="spliced: real myo_readings segments "
                                                                          "(needs data)")
    data: str | None = Field(None, min_length=1, description="the shared recordings folder (for emg 'spliced')")
    alpha_sigma_offline: float = Field(0.25, ge=0, description="x alpha_mu, the offline study's (the paper: 0.25)")
    wrist_delay: float = Field(1 / 30, ge=0, le=1.0, description="s, the simulated wrist actuator's transport "
                                                                 "delay (one step)")
    bin_steps: int = Field(100, ge=1, description="steps per bin of the learning curves")
    last_steps: int = Field(3000, ge=1, description="the final period compared (the paper: the last 3000 steps)")

    @model_validator(mode="before")
    @classmethod
    def _legacy(cls, data: Any) -> Any:
        """Read a config.json of an earlier version: ``alpha_sigma_online`` is ``alpha_sigma``; an empty
        ``extra`` (never used) is dropped."""
        if not isinstance(data, dict):
            return data
        data = dict(data)
        if "alpha_sigma_online" in data and "alpha_sigma" not in data:
            data["alpha_sigma"] = data.pop("alpha_sigma_online")
        if data.get("extra") == {}:
            del data["extra"]
        return data

    @field_validator("data")
    @classmethod
    def _spliced_needs_data(cls, v: str | None, info: ValidationInfo) -> str | None:
        if v is None and info.data.get("emg") == "spliced":
            raise PydanticCustomError("needs_data", "emg 'spliced' needs the shared recordings folder")
        return v

    @field_validator("last_steps")
    @classmethod
    def _enough_steps(cls, v: int, info: ValidationInfo) -> int:
        d = info.data
        if not {"rate", "prelearning_min", "learning_min", "offline_passes", "bin_steps"} <= set(d):
            return v  # an earlier field is wrong: that error is reported
        n_pre = round(d["prelearning_min"] * 60 * d["rate"])
        n_learn = round(d["learning_min"] * 60 * d["rate"])
        n_off = round(d["offline_passes"] * n_learn)
        if n_pre < 1:
            raise PydanticCustomError("steps", "pre-learning (prelearning_min x 60 x rate) gives no step")
        if v > n_learn or d["bin_steps"] > n_learn:
            raise PydanticCustomError("steps", f"last_steps and bin_steps ({d['bin_steps']}) must fit in the "
                                               f"{n_learn} steps of learning (learning_min x 60 x rate)")
        if v > n_off:
            raise PydanticCustomError("steps", f"must fit in the {n_off} steps of the offline study (offline_passes "
                                               "x the learning steps)")
        return v

    #: the quick run (tests, CI): 2 trials of 8 min, 1.5 offline passes
    QUICK: ClassVar[Mapping[str, Any]] = {"trials": 2, "learning_min": 8.0, "offline_passes": 1.5}


# ---------------------------------------------------------------------------- the user's stream
def user_stream(cfg: Config2013, seed: int, progress=None) -> dict[str, np.ndarray]:
    """Simulate the closed-loop user for pre-learning + learning; returns per-step signals."""
    emg = None
    if cfg.emg == "spliced":  # the model makes sure data is given
        folder = Path(cfg.data) / "myo_readings" / "_readings_right_hand" / "12345-1"
        emg = SplicedEMG.from_myo_session(folder, seed=seed)
    env = WristEnv(dt=1.0 / cfg.rate, emg=emg)
    env.reset(seed=seed)
    target = WristTarget()
    T = int(round((cfg.prelearning_min + cfg.learning_min) * 60 * cfg.rate))
    out = {k: np.zeros(T) for k in ("elbow", "hand", "d_elbow", "d_hand", "ch12", "ch34", "target")}
    arm = env.arm
    for t in range(T):
        v_user, _ = env.user_step()
        arm.step([v_user[0], v_user[1], 0.0])
        p, v = arm.servo.position, arm.servo.velocity
        out["elbow"][t], out["hand"][t] = p[0], p[1]
        out["d_elbow"][t], out["d_hand"][t] = v[0], v[1]
        out["ch12"][t], out["ch34"][t] = env.emg_diff
        out["target"][t] = target(p[0], p[1])
        if progress is not None and t % 1000 == 0:
            progress(1000)
    out["n_pre"] = np.array(int(round(cfg.prelearning_min * 60 * cfg.rate)))
    return out


def predictions(cfg: Config2013, s: dict[str, np.ndarray], order: np.ndarray) -> tuple[np.ndarray, Horde]:
    """Online normalised predictions P (1 - gamma_p) of elbow, hand and wrist target along ``order``, and the
    prediction learners (:func:`~myolearn.experiments.presets.pilarski2013.prediction_horde`) that made them.

    ``order`` lists the stream's steps in the order they are experienced
    (one pass online; pre-learning then several passes offline). The
    prediction learners start at the first step (in pre-learning).
    """
    coder = prediction_coder()
    X = coder.indices_batch(np.stack([s[k][order] for k in PRED_INPUTS], axis=1))
    sig = np.stack([s["elbow"][order], s["hand"][order], s["target"][order]], axis=1)
    h = prediction_horde(cfg, coder)
    P = h.learn_batch(X, sig[1:])  # cumulant of step t -> t+1 is the signal at t+1
    return P * (1.0 - cfg.gamma_p), h


def run_controllers(cfg: Config2013, s: dict[str, np.ndarray], order: np.ndarray, n_pre: int, P: np.ndarray,
                    sigma_frac: float, seed: int) -> dict[str, dict[str, np.ndarray]]:
    """Every controller through the steps ``order`` (the first ``n_pre`` under Direct W-Reactive); an ACRL
    controller's result holds its trained learner as ``"learner"``."""
    target = s["target"][order]
    cols = {k: s[k][order] for k in RANGES if k != "wrist"}
    cols.update({"P_elbow": P[:, 0], "P_hand": P[:, 1], "P_wrist": P[:, 2], "wrist": np.zeros(len(order))})
    act = WristActuator(dt=1.0 / cfg.rate, gain=cfg.direct_gain, delay=cfg.wrist_delay, v_max=cfg.v_max)
    T = len(order)
    res = {}
    for i, name in enumerate(CONTROLLERS):
        mode = np.zeros(T, dtype=np.int64)
        goal = target.copy()
        if name == "Direct W-Predictive":
            goal[n_pre:] = P[n_pre:, 2]
        learner = None
        O = np.zeros((T, 1))
        w_col = -1
        if name in ACRL:
            mode[n_pre:] = 1
            names = STATE[name]
            O = np.stack([cols[k] for k in names], axis=1)
            w_col = names.index("wrist")
            learner = acrl_learner(cfg, name, seed * 100 + i, sigma_frac)
        r = run_wrist(O, target, mode, goal=goal, learner=learner, w_col=w_col, actuator=act)
        r["target"] = target
        r["prediction"] = P[:, 2]
        if learner is not None:
            r["sigma_end"] = learner.sigma.copy()
            r["learner"] = learner
        res[name] = r
    return res


# ---------------------------------------------------------------------------- analysis
def _bins(r: np.ndarray, k: int) -> np.ndarray:
    n = len(r) // k
    return r[: n * k].reshape(n, k).mean(axis=1)


def notch_ci(x: np.ndarray) -> tuple[float, float, float]:
    """Median and its 95 % confidence interval as box-plot notches draw it (1.57 IQR / sqrt(n))."""
    q1, med, q3 = np.percentile(x, [25, 50, 75])
    h = 1.57 * (q3 - q1) / np.sqrt(len(x))
    return float(med), float(med - h), float(med + h)


def lead_times(theta: np.ndarray, target: np.ndarray, rate: float, window_s: float = 2.0,
               move: float = 0.05) -> np.ndarray:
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
        if np.any(np.abs(np.diff(target[c - w:c])) > 0.1):  # another change in the window
            continue
        d = np.sign(target[c] - target[c - 1])
        above = (theta[c - w:c + w] - theta[c - w]) * d > move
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
            leads = np.concatenate([lead_times(r[name]["theta"][-int(5 * 60 * cfg.rate):],
                                               r[name]["target"][-int(5 * 60 * cfg.rate):], cfg.rate) for r in runs])
            m[phase][name] = {
                "curve_mean": curve.mean(axis=0).tolist(), "curve_std": curve.std(axis=0).tolist(),
                "last_median": med, "last_ci95": [lo, hi], "last_mean": float(pooled_last.mean()),
                "first_mean": float(rw[:, :last].mean()),
                "first20min_mean": float(rw[:, : int(20 * 60 * cfg.rate)].mean()),
                "lead_s_median": float(np.median(leads)) if len(leads) else None, "lead_events": int(len(leads)),
            }
    pre = np.concatenate([r["Direct W-Reactive"]["reward"][:n_pre] for r in online])
    m["prelearning_reactive"] = dict(zip(("median", "ci_low", "ci_high"), notch_ci(pre), strict=True))
    m["prelearning_reactive"]["mean"] = float(pre.mean())
    # time for Direct W-Predictive to reach a viable policy: its error averaged over 10 bins (~33 s) first
    # within 1.5 times its final error (last 3000 steps)
    curve = np.array(m["online"]["Direct W-Predictive"]["curve_mean"])
    final = m["online"]["Direct W-Predictive"]["last_mean"]
    smooth = np.array([curve[i:i + 10].mean() for i in range(max(1, len(curve) - 9))])
    ok = np.flatnonzero(smooth >= 1.5 * final)
    t_viable = None if len(ok) == 0 else float(ok[0] * k / cfg.rate / 60)
    on, off = m["online"], m["offline"]
    dp = on["Direct W-Predictive"]["last_median"]
    claims = [
        {"claim": "Direct W-Predictive reaches a viable policy within about 2.5 min",
         "held": t_viable is not None and t_viable <= 3.0,
         "values": {"minutes_to_viable": t_viable,
                    "viable_means": "33 s mean error within 1.5x its final (last 3000 steps) error"}},
        {"claim": "Direct W-Predictive earns more reward than every ACRL method (last 3000 steps)",
         "held": all(dp > on[a]["last_median"] for a in ACRL),
         "values": {n: on[n]["last_median"] for n in ("Direct W-Predictive", *ACRL)}},
        {"claim": "the ACRL methods improve over learning",
         "held": all(on[a]["last_mean"] > on[a]["first_mean"] for a in ACRL),
         "values": {a: {"first_3000": on[a]["first_mean"], "last_3000": on[a]["last_mean"]} for a in ACRL}},
        {"claim": "offline, W-Predictive ACRL learns fastest of the ACRL methods",
         "held": off["W-Predictive ACRL"]["first20min_mean"] > max(off[a]["first20min_mean"] for a in ACRL[:2]),
         "values": {a: off[a]["first20min_mean"] for a in ACRL}},
        {"claim": "the predictive controllers start moving before the target changes, the reactive one after",
         "held": (on["Direct W-Predictive"]["lead_s_median"] or -1) > 0 > (on["Direct W-Reactive"]["lead_s_median"]
                                                                             or 1),
         "values": {n: on[n]["lead_s_median"] for n in CONTROLLERS}},
    ]
    m["claims"] = claims
    n_learn = int(round(cfg.learning_min * 60 * cfg.rate))
    m["protocol"] = {"steps_prelearning": n_pre, "steps_learning": n_learn, "rate_hz": cfg.rate, "trials": cfg.trials,
                     "offline_steps": int(round(cfg.offline_passes * n_learn))}
    return m


# ---------------------------------------------------------------------------- figures
def figures(cfg: Config2013, report, online, offline, metrics, n_pre) -> None:
    import matplotlib.pyplot as plt

    colours = dict(zip(CONTROLLERS, ("#555555", "#d62728", "#1f77b4", "#2ca02c", "#9467bd"), strict=True))
    for phase in ("online", "offline"):
        fig, ax = plt.subplots(figsize=(9, 4.2))
        for name in CONTROLLERS:
            c = np.array(metrics[phase][name]["curve_mean"])
            sd = np.array(metrics[phase][name]["curve_std"])
            t = (np.arange(len(c)) + 0.5) * cfg.bin_steps / cfg.rate / 60
            ax.plot(t, c, color=colours[name], label=name, lw=1.2)
            ax.fill_between(t, c - sd, c + sd, color=colours[name], alpha=0.12)
        ax.axhline(metrics["prelearning_reactive"]["mean"], color="k", ls=":", lw=1,
                   label="Direct W-Reactive in pre-learning")
        ax.set_xlabel(f"{phase} learning time (min)")
        ax.set_ylabel(f"reward per step (mean of {cfg.bin_steps}-step bins)")
        ax.legend(fontsize=8, loc="lower right")
        ax.set_title(f"Learning curves, {phase} (n = {len(online if phase == 'online' else offline)})")
        report.figure(fig, f"learning_curves_{phase}", f"Like Fig. {3 if phase == 'online' else 4}a: binned reward "
                      "over learning, mean and spread (one standard deviation) over trials.")
        fig, ax = plt.subplots(figsize=(9, 4))
        runs = online if phase == "online" else offline
        data = [np.concatenate([r["Direct W-Reactive"]["reward"][:n_pre] for r in online])]
        data += [np.concatenate([r[n]["reward"][-cfg.last_steps:] for r in runs]) for n in CONTROLLERS]
        ax.boxplot(data, notch=True, showfliers=False)
        ax.set_xticks(range(1, len(data) + 1), ["W-Reactive\n(pre-learning)"] + [n.replace(" ", "\n", 1)
                                                                                   for n in CONTROLLERS], fontsize=8)
        ax.set_ylabel("reward per step")
        ax.set_title(f"Last {cfg.last_steps} steps of {phase} learning (notches: 95 % CI of the median)")
        report.figure(fig, f"boxplots_{phase}", f"Like Fig. {3 if phase == 'online' else 4}b: quartiles of the reward "
                      f"over the last {cfg.last_steps} steps, against Direct W-Reactive in pre-learning.")
    fig, axes = plt.subplots(2, 4, figsize=(13, 5), sharey=True)
    span = int(40 * cfg.rate)
    for row, runs in enumerate((online, offline)):
        for col, name in enumerate(("Direct W-Predictive", "Full-Reactive ACRL", "W-Predictive ACRL",
                                    "EH-Predictive ACRL")):
            r = runs[0][name]
            t = np.arange(min(span, len(r["target"]))) / cfg.rate  # 40 s, or the whole run when shorter
            axes[row, col].plot(t, r["target"][-span:], color="0.6", lw=2)
            axes[row, col].plot(t, r["theta"][-span:], color="#d62728", lw=1)
            axes[row, col].set_title(f"{name}\n({'online' if row == 0 else 'offline'})", fontsize=9)
    axes[1, 0].set_xlabel("time (s)")
    axes[0, 0].set_ylabel("wrist (rad)")
    report.figure(fig, "wrist_trajectories", "Like Fig. 5: target (grey) and achieved (red) wrist angle in the last "
                  "40 s of online (top) and offline (bottom) learning.")
    fig, axes = plt.subplots(1, 4, figsize=(13, 3.2), sharey=True)
    cases = (("Direct W-Reactive", online, -1), ("Direct W-Predictive", online, -1),
             ("Direct W-Predictive", online, 0), ("W-Predictive ACRL", offline, -1))
    for ax, (name, runs, where) in zip(axes, cases, strict=True):
        r = runs[0][name]
        tg = r["target"]
        ch = np.flatnonzero(np.abs(np.diff(tg)) > 0.1) + 1
        ch = ch[ch > n_pre + 60] if where == 0 else ch[ch < len(tg) - 60]
        ax.set_title(f"{name}\n{'start' if where == 0 else 'end'} of {'online' if runs is online else 'offline'}",
                     fontsize=9)
        if len(ch) == 0:  # a run too short for a target change there
            ax.text(0.5, 0.5, "no target change", transform=ax.transAxes, ha="center")
            continue
        c = ch[0] if where == 0 else ch[-1]
        sl = slice(max(c - int(2 * cfg.rate), 0), c + int(2 * cfg.rate))
        t = (np.arange(sl.start, min(sl.stop, len(tg))) - c) / cfg.rate
        ax.plot(t, tg[sl], color="0.6", lw=2, label="target")
        ax.plot(t, r["theta"][sl], color="#d62728", lw=1.2, label="achieved")
        ax.plot(t, r["prediction"][sl], "--", color="#1f77b4", lw=1, label="predicted")
        ax.axvline(0, color="k", lw=0.5)
        ax.set_xlabel("time from target change (s)")
    axes[0].legend(fontsize=7)
    report.figure(fig, "anticipation", "Like Fig. 6: 4 s around a target change: target (grey), achieved (red) and "
                  "predicted (dashed blue) wrist angle.")


# ---------------------------------------------------------------------------- the report's notes
NOTES = [
    "Each trial simulates the closed-loop user once (new seed = new session) and runs all five controllers "
    "through the same stream; the user's elbow and hand (and so the wrist target) do not depend on the wrist, so "
    "this is the online protocol with a paired comparison.",
    "Tile coding read as joint tilings of all inputs at two resolutions: ACRL N = 3 and 5 with 5 tilings each "
    "(m = 11), predictions N = 4 and 9 with 8 tilings each (m = 17), plus a bias unit.",
    "Prediction traces decay by gamma_p lambda_p (the printed form omits gamma; see the README).",
    "Controllers see normalised predictions P (1 - gamma_p); Direct W-Predictive steers towards P_w* (1 - gamma_p).",
    "Direct controllers: v = clip(10 (goal - wrist), +-3 rad/s), 'as quickly as possible' without chattering.",
    "The simulated user, its EMG and the wrist target table for closed-hand poses are ours (see README).",
    "'Viable policy': Direct W-Predictive's error averaged over 10 bins (about 33 s) first comes within 1.5 times "
    "its final error (mean of the last 3000 steps); minutes counted from the start of learning.",
    "Anticipation lead: per target change (no other change within 2 s), seconds between the start of the wrist's "
    "final approach (staying 0.05 rad past its earlier position, toward the new target) and the change, over the "
    "last 5 min; positive = anticipation.",
    "The simulated wrist actuator (and the 2013 arm) has a one-step (33 ms) transport delay and a 50 ms lag: the "
    "paper's 'minor but consistent delay'. With 0.1 s the ACRL learners, whose actor traces decay by 0.29 per "
    "step, barely learn in 21 min.",
]


# ---------------------------------------------------------------------------- the replication's steps
@dataclass
class Results2013:
    """What :meth:`Pilarski2013.simulate` gives: per trial, each controller's online and offline results
    (:func:`run_controllers`), and the number of pre-learning steps."""

    online: list[dict[str, dict[str, Any]]]
    offline: list[dict[str, dict[str, Any]]]
    n_pre: int


class Pilarski2013(Replication[Config2013]):
    """The 2013 protocol (see the module docstring). Seeds: trial k's user ``seed(k)``, its ACRL learners
    ``100 seed(k) + i`` (i: the controller's place in :data:`CONTROLLERS`) online, ``100 (seed(k) + 500) + i``
    offline."""

    name = "pilarski2013"
    title = "Pilarski, Dick and Sutton 2013: prediction learning for multi-joint control"
    paper = ("Real-time prediction learning for the simultaneous actuation of multiple prosthetic joints (ICORR "
             "2013), replicated with a simulated user and arm.")
    config = Config2013
    notes = NOTES

    def work(self, cfg: Config2013) -> int:
        """Steps of the simulated user, over every trial."""
        return cfg.trials * int(round((cfg.prelearning_min + cfg.learning_min) * 60 * cfg.rate))

    def simulate(self, run: Run[Config2013]) -> Results2013:
        """Per trial: the user's stream, then the five controllers through it online and offline, each
        phase's learners saved once it ends."""
        cfg = run.cfg
        n_pre = int(round(cfg.prelearning_min * 60 * cfg.rate))
        n_learn = int(round(cfg.learning_min * 60 * cfg.rate))
        T = n_pre + n_learn
        online, offline = [], []
        for trial in range(cfg.trials):
            seed = run.seed(trial)
            s = user_stream(cfg, seed, progress=run.progress)
            order = np.arange(T)
            P, horde = predictions(cfg, s, order)
            online.append(run_controllers(cfg, s, order, n_pre, P, cfg.alpha_sigma, seed))
            self._save(run, trial, "online", horde, online[-1], T)
            n_off = int(round(cfg.offline_passes * n_learn))
            off_order = np.concatenate([np.arange(n_pre), n_pre + (np.arange(n_off) % n_learn)])
            P_off, horde = predictions(cfg, s, off_order)
            offline.append(run_controllers(cfg, s, off_order, n_pre, P_off, cfg.alpha_sigma_offline, seed + 500))
            self._save(run, trial, "offline", horde, offline[-1], len(off_order))
            del horde
        return Results2013(online, offline, n_pre)

    @staticmethod
    def _save(run: Run[Config2013], trial: int, phase: str, horde: Horde, res: dict[str, dict[str, Any]],
              steps: int) -> None:
        """Save each controller's trained learners as its live preset's (``predictions``, and ``acrl`` for an
        ACRL controller): ``checkpoints/<preset slug>.npz`` online, ``<slug>-offline.npz`` offline. The
        result's learners are dropped once saved."""
        slugs = {name: slug for slug, name in CONTROLLER_SLUGS.items()}
        coder = prediction_coder().config()
        for name in CONTROLLERS:
            learners: dict[str, Any] = {"predictions": horde}
            ac = res[name].pop("learner", None)
            if ac is not None:
                learners["acrl"] = ac
            slug = slugs[name]
            run.save(f"{slug}.npz" if phase == "online" else f"{slug}-offline.npz", trial, learners, {
                "preset": f"pilarski2013/{slug}", "controller": name, "trial": trial + 1, "phase": phase,
                "steps": steps, "coders": {"predictions": coder}}, phase=phase)

    def analyse(self, cfg: Config2013, results: Results2013) -> dict[str, Any]:
        return analyse(cfg, results.online, results.offline, results.n_pre)

    def tables(self, cfg: Config2013, metrics: dict[str, Any]) -> list[tuple[str, list[dict[str, Any]]]]:
        on, off = metrics["online"], metrics["offline"]
        return [("Summary (reward per step = -|wrist error| in rad)",
                 [{"controller": n, "online last-3000 median": on[n]["last_median"], "95% CI": on[n]["last_ci95"],
                   "offline last-3000 median": off[n]["last_median"], "anticipation lead (s)": on[n]["lead_s_median"]}
                  for n in CONTROLLERS])]

    def figures(self, cfg: Config2013, results: Results2013, metrics: dict[str, Any], report: Any) -> None:
        figures(cfg, report, results.online, results.offline, metrics, results.n_pre)

    def summary(self, cfg: Config2013, metrics: dict[str, Any]) -> list[str]:
        on, off = metrics["online"], metrics["offline"]
        lines = [f"{'controller':22s} {'online median':>14s} {'offline median':>15s} {'lead (s)':>9s}"]
        for n in CONTROLLERS:
            lead = on[n]["lead_s_median"]
            lines.append(f"{n:22s} {on[n]['last_median']:14.3f} {off[n]['last_median']:15.3f} "
                         f"{'' if lead is None else f'{lead:9.2f}'}")
        return lines


REPLICATION = Pilarski2013()
#: ``run_2013(cfg, out, progress=True, echo=print)``: :meth:`Pilarski2013.run` (the driver's template)
run_2013 = REPLICATION.run
