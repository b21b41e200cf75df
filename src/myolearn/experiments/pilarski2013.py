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
from ..report.html import PAPER_HERE_HEADING, is_quick, paper_here_rows, quick_label
from .driver import Replication, ReplicationConfig, Run
from .pilarski2013_analysis import analyse, lead_times
from .pilarski2013_readings import (
    READINGS,
    acrl_learner_for,
    is_preset_reading,
    prediction_learners,
    reading_rows,
    reading_summary,
)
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
    prediction_coder,
)

__all__ = [
    "Config2013",
    "Pilarski2013",
    "REPLICATION",
    "CONTROLLERS",
    "ACRL",
    "run_2013",
    "user_stream",
    "predictions",
    "run_controllers",
    "analyse",
    "lead_times",
    "acrl_coder",
    "prediction_coder",
]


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
    offline_passes: float = Field(2.5, gt=0, description="passes through each learning phase offline (the paper: 2.5)")
    emg: Literal["synthetic", "spliced"] = Field(
        "synthetic", description="spliced: real myo_readings segments (needs data)"
    )
    data: str | None = Field(None, min_length=1, description="the shared recordings folder (for emg 'spliced')")
    alpha_sigma_offline: float = Field(0.25, ge=0, description="x alpha_mu, the offline study's (the paper: 0.25)")
    wrist_delay: float = Field(
        1 / 30, ge=0, le=1.0, description="s, the simulated wrist actuator's transport delay (one step)"
    )
    bin_steps: int = Field(100, ge=1, description="steps per bin of the learning curves")
    last_steps: int = Field(3000, ge=1, description="the final period compared (the paper: the last 3000 steps)")
    tiling: Literal["joint", "per_axis"] = Field(
        "joint",
        description="'two levels on each signal axis': joint "
        "tilings of all inputs (the live presets'), or each input alone",
    )
    trace_decay: Literal["gamma_lambda", "lambda"] = Field(
        "gamma_lambda", description="traces decay by gamma lambda, or by lambda alone (the printed pseudocode)"
    )
    readings: list[Literal["per_axis_tiles", "printed_trace_decay"]] = Field(
        default_factory=lambda: ["per_axis_tiles", "printed_trace_decay"],
        description="other readings run beside this one over the same users (pilarski2013_readings.READINGS)",
    )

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
        if v is not None and info.data.get("emg") == "synthetic":  # no config records data it did not read
            raise PydanticCustomError(
                "no_data",
                "emg 'synthetic' reads no recordings (set emg 'spliced' to splice real myo_readings segments)",
            )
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
            raise PydanticCustomError(
                "steps",
                f"last_steps and bin_steps ({d['bin_steps']}) must fit in the "
                f"{n_learn} steps of learning (learning_min x 60 x rate)",
            )
        if v > n_off:
            raise PydanticCustomError(
                "steps", f"must fit in the {n_off} steps of the offline study (offline_passes x the learning steps)"
            )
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
    coder, h = prediction_learners(cfg)  # the live preset's, or the configured reading's
    X = coder.indices_batch(np.stack([s[k][order] for k in PRED_INPUTS], axis=1))
    sig = np.stack([s["elbow"][order], s["hand"][order], s["target"][order]], axis=1)
    P = h.learn_batch(X, sig[1:])  # cumulant of step t -> t+1 is the signal at t+1
    return P * (1.0 - cfg.gamma_p), h


def run_controllers(
    cfg: Config2013,
    s: dict[str, np.ndarray],
    order: np.ndarray,
    n_pre: int,
    P: np.ndarray,
    sigma_frac: float,
    seed: int,
) -> dict[str, dict[str, np.ndarray]]:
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
            learner = acrl_learner_for(cfg, name, seed * 100 + i, sigma_frac)
        r = run_wrist(O, target, mode, goal=goal, learner=learner, w_col=w_col, actuator=act)
        r["target"] = target
        r["prediction"] = P[:, 2]
        if learner is not None:
            r["sigma_end"] = learner.sigma.copy()
            r["learner"] = learner
        res[name] = r
    return res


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
    "'Viable policy': the 33 s (1000-step) mean of |P_w* (1 - gamma_p) - wrist target|, the goal Direct "
    "W-Predictive steers to, first within 1.5 times its mean over the last steps; minutes from the start of "
    "learning (the predictions learn from the first step of pre-learning) to the end of that window.",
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
    #: the other readings' (``cfg.readings``) online and offline results, over the same users
    readings: dict[str, tuple[list, list]] | None = None


class Pilarski2013(Replication[Config2013]):
    """The 2013 protocol (see the module docstring). Seeds: trial k's user ``seed(k)``, its ACRL learners
    ``100 seed(k) + i`` (i: the controller's place in :data:`CONTROLLERS`) online, ``100 (seed(k) + 500) + i``
    offline."""

    name = "pilarski2013"
    title = "Pilarski, Dick and Sutton 2013: prediction learning for multi-joint control"
    paper = (
        "Real-time prediction learning for the simultaneous actuation of multiple prosthetic joints (ICORR "
        "2013), replicated with a simulated user and arm."
    )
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
        n_off = int(round(cfg.offline_passes * n_learn))
        off_order = np.concatenate([np.arange(n_pre), n_pre + (np.arange(n_off) % n_learn)])
        others = {name: cfg.with_updates(**READINGS[name][0], readings=[]) for name in cfg.readings}
        online, offline = [], []
        readings: dict[str, tuple[list, list]] = {name: ([], []) for name in others}
        for trial in range(cfg.trials):
            seed = run.seed(trial)
            s = user_stream(cfg, seed, progress=run.progress)
            for name, c in [("", cfg), *others.items()]:
                on, off = (online, offline) if not name else readings[name]
                P, horde = predictions(c, s, np.arange(T))
                on.append(run_controllers(c, s, np.arange(T), n_pre, P, c.alpha_sigma, seed))
                if not name:
                    self._save(run, trial, "online", horde, on[-1], T)
                P_off, horde = predictions(c, s, off_order)
                off.append(run_controllers(c, s, off_order, n_pre, P_off, c.alpha_sigma_offline, seed + 500))
                if not name:
                    self._save(run, trial, "offline", horde, off[-1], len(off_order))
                if name:  # the other readings' learners are not kept
                    for res in (on[-1], off[-1]):
                        for r in res.values():
                            r.pop("learner", None)
                del horde
        return Results2013(online, offline, n_pre, readings)

    @staticmethod
    def _save(
        run: Run[Config2013], trial: int, phase: str, horde: Horde, res: dict[str, dict[str, Any]], steps: int
    ) -> None:
        """Save each controller's trained learners as its live preset's (``predictions``, and ``acrl`` for an
        ACRL controller): ``checkpoints/<preset slug>.npz`` online, ``<slug>-offline.npz`` offline. The
        result's learners are dropped once saved."""
        slugs = {name: slug for slug, name in CONTROLLER_SLUGS.items()}
        coder = prediction_learners(run.cfg)[0].config()
        preset = is_preset_reading(run.cfg)  # a live preset takes the learners of its own reading only
        for name in CONTROLLERS:
            learners: dict[str, Any] = {"predictions": horde}
            ac = res[name].pop("learner", None)
            if ac is not None:
                learners["acrl"] = ac
            slug = slugs[name]
            run.save(
                f"{slug}.npz" if phase == "online" else f"{slug}-offline.npz",
                trial,
                learners,
                {
                    "preset": f"pilarski2013/{slug}" if preset else None,
                    "controller": name,
                    "trial": trial + 1,
                    "phase": phase,
                    "steps": steps,
                    "coders": {"predictions": coder},
                },
                phase=phase,
            )

    def analyse(self, cfg: Config2013, results: Results2013) -> dict[str, Any]:
        """:func:`analyse`, and each other reading's summary under ``"readings"`` (this run's first)."""
        m = analyse(cfg, results.online, results.offline, results.n_pre)
        if results.readings:
            m["readings"] = {f"{cfg.tiling} tiles, {cfg.trace_decay} decay (this run)": reading_summary(m)}
            for name, (on, off) in results.readings.items():
                m["readings"][name] = reading_summary(
                    analyse(cfg.with_updates(**READINGS[name][0]), on, off, results.n_pre)
                )
        m["quick"] = is_quick(cfg)
        m["claims"] = quick_label(m["claims"], m["quick"])
        return m

    def tables(self, cfg: Config2013, metrics: dict[str, Any]) -> list[tuple[str, list[dict[str, Any]]]]:
        on, off = metrics["online"], metrics["offline"]
        return [
            (PAPER_HERE_HEADING, paper_here_rows(metrics["claims"])),
            (
                "Summary (reward per step = -|wrist error| in rad)",
                [
                    {
                        "controller": n,
                        "online last-3000 median": on[n]["last_median"],
                        "95% CI": on[n]["last_ci95"],
                        "offline last-3000 median": off[n]["last_median"],
                        "anticipation lead (s)": on[n]["lead_s_median"],
                    }
                    for n in CONTROLLERS
                ],
            ),
        ] + (
            [
                (
                    "The paper's readings side by side (the same simulated users): tile coding and trace decay",
                    reading_rows(metrics["readings"]),
                )
            ]
            if metrics.get("readings")
            else []
        )

    def figures(self, cfg: Config2013, results: Results2013, metrics: dict[str, Any], report: Any) -> None:
        from .pilarski2013_figures import figures

        figures(cfg, report, results.online, results.offline, metrics, results.n_pre)

    def summary(self, cfg: Config2013, metrics: dict[str, Any]) -> list[str]:
        on, off = metrics["online"], metrics["offline"]
        lines = [f"{'controller':22s} {'online median':>14s} {'offline median':>15s} {'lead (s)':>9s}"]
        for n in CONTROLLERS:
            lead = on[n]["lead_s_median"]
            lines.append(
                f"{n:22s} {on[n]['last_median']:14.3f} {off[n]['last_median']:15.3f} "
                f"{'' if lead is None else f'{lead:9.2f}'}"
            )
        return lines


REPLICATION = Pilarski2013()
#: ``run_2013(cfg, out, progress=True, echo=print)``: :meth:`Pilarski2013.run` (the driver's template)
run_2013 = REPLICATION.run
