"""The 2011 human-reward study: which behaviours of the (simulated) trainer teach the actor-critic to track.

The paper's person trained the arm by +/-0.5 key presses for 300k steps
("under 10 minutes" of interaction) and the learned policy tracked the
targets for the majority of the test session. What the person did is not
printed, so this study makes the trainer's behaviour its variable
(:class:`TrainerBehaviour`, one :class:`~myolearn.control.trainer.SimulatedTrainer`
each) together with the learner's side of the credit assignment: the human
reward's trace decay (``r <- decay r + r_h`` per 5 ms step, the paper's 0.01
up to 0.995) and lambda. The behaviours:

* discrete presses, or a held key auto-repeating (30 presses/s after 0.5 s,
  a keyboard's) while the arm is on target or closing in (``hold``), with
  the ``-`` key held too while it is away and not closing in
  (``hold_negative``);
* approval of a held pose at full rate (``on_target_rate`` 1) or at a
  quarter of it (0.25: people tire of approving a correct pose);
* reaction delay (median 0 to 0.5 s) and the wrong-sign rate (0 to 10 %).

Every behaviour a study uses is named (:data:`NAMED_BEHAVIOURS`) and each
is checked against what a person can plausibly produce
(:meth:`TrainerBehaviour.implausible`: a reaction time of at least
:data:`MIN_REACTION` s, key changes no faster than :data:`MIN_KEY` s, at most
:data:`MAX_REPEAT` auto-repeats/s and at least :data:`MIN_SLIPS` wrong
presses). Each named behaviour trains a fresh learner for ``steps`` steps on
the training session and is evaluated, learning frozen, on the test session;
a heat map varies the two parameters that matter most
(:class:`HumanRewardStudy` ``heat_x``, ``heat_y``) around one named behaviour.
The 2011 replication (:mod:`myolearn.experiments.pilarski2011`) runs the
study (its ``study`` key) on the simulated subject and, with ``--data``, on
the Myo recordings (every participant's, one dataset each, with all
participants), and holds its human-reward claim only if one plausible named
behaviour puts every joint on target for the majority of the test session on
every dataset studied (:func:`study_claim`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pydantic import Field, model_validator

from ..config import ConfigModel
from ..control.trainer import SimulatedTrainer

__all__ = [
    "TrainerBehaviour",
    "NamedBehaviour",
    "NAMED_BEHAVIOURS",
    "HumanRewardStudy",
    "HEAT_AXES",
    "MIN_REACTION",
    "MIN_KEY",
    "MAX_REPEAT",
    "MIN_SLIPS",
    "MAJORITY",
    "run_behaviour",
    "run_study",
    "study_claim",
    "study_rows",
    "study_tables",
    "study_summary",
    "heat_map_figure",
    "sigma_by_activity",
]

#: s: the shortest median reaction time a person plausibly keeps up (simple visual reaction times are 0.2-0.3 s)
MIN_REACTION = 0.2
#: s: the shortest time a key stays down or up (tapping faster than about 7 times a second is not sustained)
MIN_KEY = 0.1
#: presses/s: a keyboard's fastest auto-repeat
MAX_REPEAT = 30.0
#: the smallest wrong-sign rate a person keeps over 10 minutes of training (one slip in 50 decisions)
MIN_SLIPS = 0.02
#: fraction of the test session on target that is "the majority" (every joint must exceed it)
MAJORITY = 0.5


class TrainerBehaviour(ConfigModel):
    """The simulated trainer's behaviour: the :class:`~myolearn.control.trainer.SimulatedTrainer` arguments
    a person chooses (its defaults: sparse discrete presses, the replication's trainer before the study)."""

    hold: bool = Field(False, description="approve with a held key that auto-repeats, not discrete presses")
    hold_negative: bool = Field(False, description="with hold: hold '-' down while the arm is away and not closing in")
    on_target_rate: float = Field(
        0.25,
        ge=0,
        le=1,
        description="approval while the arm rests on target, as a fraction of the full rate (1: keeps approving)",
    )
    reaction_median: float = Field(0.5, ge=0, le=3, description="s, the median reaction time (log-normal)")
    reaction_spread: float = Field(0.3, ge=0, le=2, description="the reaction time's log-normal spread")
    inconsistency: float = Field(0.1, ge=0, le=1, description="probability that a decision has the wrong sign")
    press_rate: float = Field(1.5, ge=0, le=50, description="discrete presses per s while something deserves comment")
    refractory: float = Field(0.4, ge=0, le=5, description="s, at least this between two discrete presses")
    repeat_delay: float = Field(0.5, ge=0, le=5, description="s a key is held before it auto-repeats")
    repeat_rate: float = Field(30.0, gt=0, le=1000, description="auto-repeated presses per s")
    min_key: float = Field(0.15, ge=0, le=5, description="s a held key stays down, or up, at least")

    @model_validator(mode="after")
    def _negative_needs_hold(self) -> TrainerBehaviour:
        if self.hold_negative and not self.hold:
            raise ValueError("hold_negative needs hold (a held '-' key beside the held '+')")
        return self

    def trainer(self, dt: float, seed: int) -> SimulatedTrainer:
        """This behaviour's simulated trainer at ``dt`` s per step."""
        return SimulatedTrainer(dt=dt, seed=seed, **self.model_dump())

    def implausible(self) -> list[str]:
        """Why a person could not produce this behaviour (empty: a person plausibly can)."""
        why = []
        if self.reaction_median < MIN_REACTION:
            why.append(f"reaction median {self.reaction_median:g} s < {MIN_REACTION:g} s")
        if self.hold and self.min_key < MIN_KEY:
            why.append(f"key changes every {self.min_key:g} s < {MIN_KEY:g} s")
        if self.hold and self.repeat_rate > MAX_REPEAT:
            why.append(f"auto-repeat {self.repeat_rate:g}/s > {MAX_REPEAT:g}/s")
        fastest = min(self.press_rate, 1.0 / self.refractory if self.refractory > 0 else np.inf)
        if fastest * MIN_KEY > 1:
            why.append(f"discrete presses at up to {fastest:g}/s > {1 / MIN_KEY:g}/s")
        if self.inconsistency < MIN_SLIPS:
            why.append(f"wrong-sign rate {self.inconsistency:g} < {MIN_SLIPS:g}")
        return why


@dataclass(frozen=True)
class NamedBehaviour:
    """A behaviour of the study: the trainer's, the learner's trace decay (per 5 ms step) and lambda."""

    description: str
    trainer: TrainerBehaviour
    trace_decay: float = 0.01
    lambda_: float = 0.3

    def implausible(self) -> list[str]:
        return self.trainer.implausible()


_TB = TrainerBehaviour
#: the study's behaviours by name (the report names them); the learner's trace and lambda are the paper's unless
#: the name says otherwise
NAMED_BEHAVIOURS: dict[str, NamedBehaviour] = {
    "sparse presses": NamedBehaviour(
        "discrete presses, 1.5/s at most one per 0.4 s, a quarter as often on target, 0.5 s late, 10 % wrong "
        "(the replication's trainer before the study)",
        _TB(),
    ),
    "presses, approving held poses": NamedBehaviour(
        "the same presses, approving a held pose at the full rate", _TB(on_target_rate=1.0)
    ),
    "held + key": NamedBehaviour(
        "+ held down (auto-repeat 30/s after 0.5 s) while the arm is on target or closing in, discrete - "
        "presses otherwise; 0.5 s late, 10 % wrong",
        _TB(hold=True, on_target_rate=1.0),
    ),
    "held +/- keys": NamedBehaviour(
        "+ held while on target or closing in, - held while away and not closing in; 0.5 s late, 10 % wrong",
        _TB(hold=True, hold_negative=True, on_target_rate=1.0),
    ),
    "held +/- keys, 0.9 trace": NamedBehaviour(
        "held +/- keys through a trace of 0.9 per step (a 50 ms time constant: the auto-repeat's presses merge)",
        _TB(hold=True, hold_negative=True, on_target_rate=1.0),
        trace_decay=0.9,
    ),
    "fast held +/- keys, 0.9 trace": NamedBehaviour(
        "held +/- keys 0.2 s late, 2 % wrong, through a 0.9 trace: the fastest and steadiest a person plausibly "
        "keeps up for 10 minutes",
        _TB(hold=True, hold_negative=True, on_target_rate=1.0, reaction_median=0.2, inconsistency=0.02),
        trace_decay=0.9,
    ),
    "instant, never wrong (not a person)": NamedBehaviour(
        "held +/- keys with no reaction delay and no slips, 0.9 trace: an upper bound, not a person",
        _TB(hold=True, hold_negative=True, on_target_rate=1.0, reaction_median=0.0, inconsistency=0.0),
        trace_decay=0.9,
    ),
}

#: what a heat map's axis may vary: a trainer field, or the learner's trace decay or lambda
HEAT_AXES = ("trace_decay", "lambda_", "reaction_median", "inconsistency", "on_target_rate")
HeatAxis = Literal["trace_decay", "lambda_", "reaction_median", "inconsistency", "on_target_rate"]
#: each heat map axis's label, with its unit
AXIS_LABELS = {
    "trace_decay": "human-reward trace decay (per 5 ms step)",
    "lambda_": "lambda (per step)",
    "reaction_median": "trainer's reaction time, median (s)",
    "inconsistency": "wrong-sign rate (fraction of decisions)",
    "on_target_rate": "approval of a held pose (fraction of the full rate)",
}
_AXIS_RANGES = {
    "trace_decay": (0.0, 0.999),
    "lambda_": (0.0, 1.0),
    "reaction_median": (0.0, 3.0),
    "inconsistency": (0.0, 1.0),
    "on_target_rate": (0.0, 1.0),
}


class HumanRewardStudy(ConfigModel):
    """The study's configuration (the 2011 replication's ``study`` key; a sweep can vary each field)."""

    enabled: bool = Field(True, description="run the study (false: the human-reward claim is the 'human' run's)")
    behaviours: list[str] = Field(
        default_factory=lambda: list(NAMED_BEHAVIOURS),
        min_length=1,
        description="named behaviours to run (NAMED_BEHAVIOURS)",
    )
    steps: int | None = Field(None, ge=1, description="training steps per behaviour; None: the run's human_steps")
    heat_base: str = Field("held +/- keys, 0.9 trace", description="the named behaviour the heat map varies")
    heat_x: HeatAxis = Field("trace_decay", description="the heat map's x parameter")
    heat_x_values: list[float] = Field(
        default_factory=lambda: [0.01, 0.5, 0.9, 0.97, 0.995], min_length=1, description="the heat map's x values"
    )
    heat_y: HeatAxis = Field("reaction_median", description="the heat map's y parameter")
    heat_y_values: list[float] = Field(
        default_factory=lambda: [0.0, 0.05, 0.1, 0.2, 0.3, 0.5], min_length=1, description="the heat map's y values"
    )

    @model_validator(mode="after")
    def _known(self) -> HumanRewardStudy:
        for name in [*self.behaviours, self.heat_base]:
            if name not in NAMED_BEHAVIOURS:
                raise ValueError(f"unknown behaviour {name!r}; the named behaviours: {', '.join(NAMED_BEHAVIOURS)}")
        if self.heat_x == self.heat_y:
            raise ValueError(f"heat_x and heat_y are both {self.heat_x!r}")
        for axis, values in ((self.heat_x, self.heat_x_values), (self.heat_y, self.heat_y_values)):
            lo, hi = _AXIS_RANGES[axis]
            bad = [v for v in values if not lo <= v <= hi]
            if bad:
                raise ValueError(f"{axis} values {bad} outside [{lo:g}, {hi:g}]")
        return self

    def cell(self, x: float, y: float) -> NamedBehaviour:
        """The heat map's behaviour at (x, y): ``heat_base`` with the two parameters set."""
        base = NAMED_BEHAVIOURS[self.heat_base]
        tr, decay, lam = base.trainer.model_dump(), base.trace_decay, base.lambda_
        for axis, v in ((self.heat_x, x), (self.heat_y, y)):
            if axis == "trace_decay":
                decay = float(v)
            elif axis == "lambda_":
                lam = float(v)
            else:
                tr[axis] = float(v)
        return NamedBehaviour(
            f"{self.heat_base} with {self.heat_x} = {x:g}, {self.heat_y} = {y:g}", TrainerBehaviour(**tr), decay, lam
        )

    def runs(self) -> int:
        """How many trainings the study does per dataset."""
        return len(self.behaviours) + len(self.heat_x_values) * len(self.heat_y_values)


# ---------------------------------------------------------------------------- running
def sigma_by_activity(
    mu_sigma: dict[str, np.ndarray], labels: np.ndarray | None, names: dict[int, str]
) -> dict[str, list[float]]:
    """Mean sigma per joint (AX-12 units) over the last training steps (``mu_sigma["window_sigma"]``, the last
    60 s), per activity of the training rows they saw (``"window_rows"``); ``names``: label -> activity name."""
    if labels is None or "window_rows" not in mu_sigma:
        return {}
    lab = np.asarray(labels)[mu_sigma["window_rows"]]
    return {
        names.get(int(v), str(int(v))): mu_sigma["window_sigma"][lab == v].mean(axis=0).tolist() for v in np.unique(lab)
    }


def run_behaviour(
    cfg: Any,
    train_rec: Any,
    test_rec: Any,
    behaviour: NamedBehaviour,
    steps: int,
    seed: int,
    trainer_seed: int,
    progress: Callable[[int], Any] | None = None,
) -> dict[str, Any]:
    """Train a fresh 2011 learner (``cfg``: a :class:`~myolearn.experiments.pilarski2011.Config2011`, its
    lambda replaced by the behaviour's) for ``steps`` steps on ``train_rec`` with ``behaviour``'s trainer and
    trace; evaluate it, learning frozen, on ``test_rec``. Returns the test's on-target fractions per joint
    (``on_target``), both together (``both``), presses per s of training, sigma at the end (AX-12 units)
    and per activity."""
    from .pilarski2011_data import ACTIVITY_NAMES
    from .pilarski2011_task import Task2011, evaluate, train
    from .presets.pilarski2011 import learner_2011

    task = Task2011(train_rec, inputs=cfg.emg_input, memory_size=cfg.four_emg_memory)  # the run's learner input
    ac = learner_2011(cfg.with_updates(lambda_=behaviour.lambda_), task.tiles(), seed=seed)
    trainer = behaviour.trainer.trainer(task.arm.dt, trainer_seed)
    tr = train(
        cfg,
        task,
        ac,
        steps,
        "human",
        seed=trainer_seed,
        trace_decay=behaviour.trace_decay,
        progress=progress,
        trainer=trainer,
    )
    ev = evaluate(Task2011(test_rec, inputs=cfg.emg_input), ac)
    names = ACTIVITY_NAMES.get(train_rec.metadata.get("source"), {})
    return {
        "on_target": ev["on_target"],
        "both": ev["both"],
        "presses_per_s": tr["presses"] / (steps * task.arm.dt),
        "sigma_end": tr["mu_sigma"]["end"][:, 2:].mean(axis=0).tolist(),
        "sigma_by_activity": sigma_by_activity(tr["mu_sigma"], train_rec.labels, names),
        "majority": bool(all(v > MAJORITY for v in ev["on_target"])),
    }


def run_study(
    cfg: Any,
    study: HumanRewardStudy,
    datasets: dict[str, tuple[Any, Any]],
    steps: int,
    seed: Callable[[int, int], int],
    heat_on: str | None = None,
    progress: Callable[[int], Any] | None = None,
) -> dict[str, Any]:
    """Run every named behaviour of ``study`` on each dataset (name -> (training, test) recordings) and the
    heat map on ``heat_on`` (default: the first dataset). Learner seeds ``seed(0, 0)``, trainers
    ``seed(0, 17)``: every behaviour meets the same learner and trainer draws. Returns
    ``{"behaviours": {dataset: {name: result}}, "heat": {...}, "plausible": {name: reasons}}``."""
    heat_on = heat_on or next(iter(datasets))
    out: dict[str, Any] = {"behaviours": {}, "plausible": {}, "steps": steps}
    for name in study.behaviours:
        out["plausible"][name] = NAMED_BEHAVIOURS[name].implausible()
    for ds, (tr, te) in datasets.items():
        out["behaviours"][ds] = {
            name: run_behaviour(cfg, tr, te, NAMED_BEHAVIOURS[name], steps, seed(0, 0), seed(0, 17), progress)
            for name in study.behaviours
        }
    tr, te = datasets[heat_on]
    grid = np.zeros((len(study.heat_y_values), len(study.heat_x_values), 2))
    for i, y in enumerate(study.heat_y_values):
        for j, x in enumerate(study.heat_x_values):
            grid[i, j] = run_behaviour(cfg, tr, te, study.cell(x, y), steps, seed(0, 0), seed(0, 17), progress)[
                "on_target"
            ]
    out["heat"] = {
        "dataset": heat_on,
        "base": study.heat_base,
        "x": study.heat_x,
        "x_values": study.heat_x_values,
        "y": study.heat_y,
        "y_values": study.heat_y_values,
        "on_target": grid.tolist(),
        "worse_joint": grid.min(axis=2).tolist(),
    }
    return out


# ---------------------------------------------------------------------------- the report
def study_claim(results: dict[str, Any], joints: list[str]) -> dict[str, Any]:
    """The human-reward claim: held only if one plausible named behaviour puts every joint within 0.1 rad of
    its target for more than :data:`MAJORITY` of the test session on every dataset studied."""
    datasets = list(results["behaviours"])
    plausible = [n for n, why in results["plausible"].items() if not why]
    reaching = [n for n in plausible if all(results["behaviours"][d][n]["majority"] for d in datasets)]

    def score(n: str) -> float:
        return min(min(results["behaviours"][d][n]["on_target"]) for d in datasets)

    best = max(plausible, key=score) if plausible else None
    values: dict[str, Any] = {
        "paper": "the majority of the test session (no number given)",
        "datasets": datasets,
        "reaching": reaching,
        "best_plausible": best,
        "steps": results["steps"],
    }
    if best is not None:
        values["best_plausible_on_target"] = {
            d: dict(zip(joints, results["behaviours"][d][best]["on_target"], strict=True)) for d in datasets
        }
        values["here"] = {"behaviour": best, **values["best_plausible_on_target"]}
    values["threshold"] = f"every joint > {MAJORITY:g} of the test time within 0.1 rad, on every dataset"
    return {
        "claim": "human reward: with a trainer behaviour a person can plausibly produce (named), the learned "
        f"policy tracks the targets for the majority of the test session ({' and '.join(datasets)})",
        "held": bool(reaching),
        "values": values,
    }


def study_rows(results: dict[str, Any], joints: list[str]) -> list[dict[str, Any]]:
    """The report's table: per dataset and named behaviour, plausible or why not, the test's on-target
    fractions, presses/s and sigma at the end."""
    rows = []
    for ds, by_name in results["behaviours"].items():
        for name, r in by_name.items():
            why = results["plausible"][name]
            b = NAMED_BEHAVIOURS[name]
            rows.append(
                {
                    "data": ds,
                    "behaviour": name,
                    "a person can": "yes" if not why else "no: " + "; ".join(why),
                    "trace decay": b.trace_decay,
                    "lambda": b.lambda_,
                    **{f"test {j} (fraction)": v for j, v in zip(joints, r["on_target"], strict=True)},
                    "test both (fraction)": r["both"],
                    "presses/s": r["presses_per_s"],
                    "sigma end (AX-12 units)": r["sigma_end"],
                    "majority": r["majority"],
                }
            )
    return rows


def heat_map_figure(results: dict[str, Any]) -> Any:
    """The heat map: the worse joint's fraction of the test session on target over the two varied parameters,
    each cell annotated, the cells above :data:`MAJORITY` outlined."""
    import matplotlib.pyplot as plt

    h = results["heat"]
    z = np.asarray(h["worse_joint"])
    fig, ax = plt.subplots(figsize=(1.3 * len(h["x_values"]) + 2.5, 0.9 * len(h["y_values"]) + 2.0))
    im = ax.imshow(z, origin="lower", cmap="viridis", vmin=0.0, vmax=1.0, aspect="auto")
    for i in range(z.shape[0]):
        for j in range(z.shape[1]):
            ax.text(
                j,
                i,
                f"{z[i, j]:.2f}",
                ha="center",
                va="center",
                fontsize=8,
                color="black" if z[i, j] > 0.6 else "white",
                fontweight="bold" if z[i, j] > MAJORITY else None,
            )
            if z[i, j] > MAJORITY:
                ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, ec="red", lw=2))
    if h["y"] == "reaction_median":  # the line below which no person reacts
        fast = [i for i, v in enumerate(h["y_values"]) if v < MIN_REACTION]
        if fast and len(fast) < len(h["y_values"]):
            ax.axhline(
                max(fast) + 0.5,
                color="tab:orange",
                ls="--",
                lw=2,
                label=f"below: reactions faster than a person's ({MIN_REACTION:g} s)",
            )
            ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=8, frameon=False)
    ax.set_xticks(range(len(h["x_values"])), [f"{v:g}" for v in h["x_values"]])
    ax.set_yticks(range(len(h["y_values"])), [f"{v:g}" for v in h["y_values"]])
    ax.set_xlabel(AXIS_LABELS[h["x"]])
    ax.set_ylabel(AXIS_LABELS[h["y"]])
    ax.set_title(f"{h['base']}: test time on target ({h['dataset']}); red: > {MAJORITY:g}", fontsize=9)
    fig.colorbar(im, ax=ax, label="worse joint's fraction of test time within 0.1 rad")
    fig.tight_layout()
    return fig


def study_tables(metrics: dict[str, Any]) -> list[tuple[str, list[dict[str, Any]]]]:
    """The report's tables of the study in a 2011 run's ``metrics`` (none without a study): the behaviours'
    (:func:`study_rows`) and the heat map's cells."""
    study = metrics.get("study")
    if study is None:
        return []
    h = study["heat"]
    heat = [
        {AXIS_LABELS[h["y"]]: y, **{f"{h['x']} = {x:g}": v for x, v in zip(h["x_values"], row, strict=True)}}
        for y, row in zip(h["y_values"], h["worse_joint"], strict=True)
    ]
    return [
        (
            f"The human-reward study ({study['steps']} training steps each): fraction of test time within 0.1 rad, "
            "per trainer behaviour",
            study_rows(study, metrics["joints"]),
        ),
        (f"Heat map ({h['dataset']}, {h['base']}): the worse joint's fraction of test time within 0.1 rad", heat),
    ]


def study_summary(metrics: dict[str, Any]) -> list[str]:
    """The printed lines of the study in a 2011 run's ``metrics`` (none without a study)."""
    study = metrics.get("study")
    if study is None:
        return []
    lines = [
        "human-reward study: fraction of test time within 0.1 rad per joint (" + ", ".join(metrics["joints"]) + ")"
    ]
    for ds, by_name in study["behaviours"].items():
        for name, r in by_name.items():
            person = "person" if not study["plausible"][name] else "not a person"
            values = " ".join(f"{v:5.2f}" for v in r["on_target"])
            lines.append(f"  {ds[:22]:22s} {name[:36]:36s} {person:12s} {values}")
    return lines
