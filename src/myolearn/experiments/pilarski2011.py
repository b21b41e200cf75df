"""Pilarski et al. 2011: an actor-critic learns two joint velocities of the Smart Arm from EMG.

The learner (the live preset's, :mod:`myolearn.experiments.presets.pilarski2011`)
sees ``(joint a, joint b, s1, s2)`` through the paper's tile coder (4,636,426
features, 101 active) and commands two AX-12 velocities in [-1023, 1023],
one step per 5 ms of a recording, cycled (:class:`Task2011`, :func:`train`,
:func:`evaluate`). Per trial, three runs from fresh learners: the goal reward
(750k steps, staged: each joint alone, then both), the simulated trainer's
presses through the paper's trace 0.01 (300k) and through a 1 s trace; then
learning is frozen and the policy runs on an independent test recording.

Data: two simulated sessions (:func:`simulated_session`), or with ``data``
the myo_readings sessions (:func:`myo_session`) or the dymnz wrist
recordings (:func:`dymnz_session`, ``dataset="dymnz"``). Each trained learner
is saved after training as the preset's checkpoint (:data:`CHECKPOINTS_2011`:
``goal.npz``, ``human.npz``, ``human-long-trace.npz``; later trials
``goal-trial2.npz``, ...). The readings of the paper are the report's notes
(:attr:`Pilarski2011.notes`); the protocol, the data and the checkpoints are
documented in ``docs/replications/pilarski2011.md``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import Field

from ..arms import SmartArm
from ..control import GoalReward, HumanRewardTrace, session_2011
from ..control.trainer import SimulatedTrainer
from ..features import TileCoder
from ..io import Recording, load_dymnz, load_myo_readings
from ..learn import ActorCritic
from ..signals import Smoother, differential, emg_prefilter
from .driver import Replication, ReplicationConfig, Run
from .presets.pilarski2011 import JOINTS_2011, AC2011Params, coder_2011, follow_2011, joint_ranges_2011, learner_2011

__all__ = ["Config2011", "Pilarski2011", "REPLICATION", "run_2011", "dymnz_session", "myo_session", "MYO_POSES",
           "CHECKPOINTS_2011"]

#: myo_readings gesture -> (elbow, wrist flexion) target in rad: rest relaxes, flexion and extension bend the
#: wrist, a fist bends the elbow (a grasp-and-retract); the EMG pairs are electrodes 5 - 2 and 7 - 4
MYO_POSES = {0: (0.9, 0.0), 1: (0.9, 0.8), 2: (0.9, -0.8), 7: (1.5, 0.0)}
MYO_PAIRS = [(4, 1), (6, 3)]


class Config2011(AC2011Params, ReplicationConfig):
    """Everything a 2011 run depends on (written to ``config.json``; ``load_config(Config2011, path)`` reads it).

    The learner's parameters (``alpha_v``, ``alpha_w``, ``gamma``,
    ``lambda_``, ``sigma_c``, ``sigma_min``) are the live preset's
    :class:`~myolearn.experiments.presets.pilarski2011.AC2011Params`.
    """

    experiment: Literal["pilarski2011"] = "pilarski2011"
    seed: int = Field(0, ge=0)
    trials: int = Field(1, ge=1, description="independent repetitions (learner seeds)")
    session_s: float = Field(300.0, ge=10.0, description="s, each simulated recording (\"approximately 5 minutes\"; "
                                                         "at least one 10 s cued activity)")
    goal_steps: int = Field(750_000, ge=1, description="steps of goal-reward training (5 ms each)")
    human_steps: int = Field(300_000, ge=1, description="steps of human-reward training, each trace")
    stage_steps: int = Field(100_000, ge=0, description="steps each joint learns alone, the other following its "
                                                        "target; 0: both learn from the start")
    trace_decay: float = Field(0.01, ge=0, lt=1, description="the human reward's trace r <- decay r + r_h, per step")
    long_trace_decay: float = Field(0.995, ge=0, lt=1, description="the longer trace run beside it, per step")
    dataset: Literal["myo_readings", "dymnz"] = Field("myo_readings", description="the recordings used with data")
    movement: str = Field("FLXEXTPROSUP", pattern=r"^[A-Z]+$", description="the dymnz recordings (file names "
                                                                            "raw_S2WA_10_<movement>_<1-3>.txt)")
    data: str | None = Field(None, min_length=1, description="the shared recordings folder; None: simulated subject")

    #: the quick run: 2 min recordings, 200k goal and 150k human steps, 30k per stage
    QUICK: ClassVar[Mapping[str, Any]] = {"session_s": 120.0, "goal_steps": 200_000, "human_steps": 150_000,
                                          "stage_steps": 30_000}


#: checkpoint file (in the run folder's ``checkpoints/``) -> (run, the live preset it is for)
CHECKPOINTS_2011 = {"goal.npz": ("goal", "pilarski2011/goal"), "human.npz": ("human", "pilarski2011/human"),
                    "human-long-trace.npz": ("human_long_trace", "pilarski2011/human")}


# ---------------------------------------------------------------------------- data
def dymnz_session(paths: list[Path], calib: Recording | None = None, dt: float = 0.005) -> Recording:
    """dymnz recordings -> a 2011-style session (s1, s2 and two joint targets) at 1/dt Hz.

    EMG: 60 Hz notch + 10 Hz high-pass at 460 Hz, rectified and smoothed
    (tau = 0.05 per sample), pairs ch1 - ch2 and ch3 - ch4, scaled by the
    training session's 99th percentile of |s|.
    """
    parts = []
    for p in paths:
        r = load_dymnz(p)
        emg = r.emg - 2048.0
        sm = Smoother(4, 0.05)(emg_prefilter(r.rate, 4)(emg))
        diff = differential(sm, [(0, 1), (2, 3)])
        data = np.hstack([diff, np.deg2rad(r.data[:, [5, 4]])])  # targets: wrist rotation <- pro/sup, flexion <- f/e
        rec = Recording(data, ["s1", "s2", "target_a", "target_b"], ["a.u.", "a.u.", "rad", "rad"],
                        ["emg", "emg", "angle", "angle"], rate=r.rate, metadata={"file": str(p)})
        parts.append(rec.resample(1.0 / dt))
    out = Recording.concatenate(parts)
    scale = calib.metadata["emg_scale"] if calib is not None else np.percentile(np.abs(out.data[:, :2]), 99, axis=0)
    out.data[:, :2] /= scale
    out.metadata.update({"emg_scale": scale, "joints": ("wrist_rotation", "wrist_flexion"), "source": "dymnz_wrist"})
    return out


def myo_session(folders: list[Path], calib: Recording | None = None, gestures=(1, 2, 7)) -> Recording:
    """myo_readings sessions -> a 2011-style session at 200 Hz (the Myo's rate: one step per 5 ms).

    Each gesture file alternates rest and the gesture every 5 s, like the
    paper's cued activities; targets follow :data:`MYO_POSES`. EMG: rectified
    and smoothed (tau = 0.05), pairs :data:`MYO_PAIRS`, scaled by the
    training session's 99th percentile of |s|.
    """
    parts = []
    for folder in folders:
        for g in gestures:
            r = load_myo_readings(Path(folder) / f"{g}.txt")
            sm = Smoother(8, 0.05)(r.data)
            diff = differential(sm, MYO_PAIRS)
            tg = np.array([MYO_POSES[int(v)] for v in r.labels])
            parts.append(Recording(np.hstack([diff, tg]), ["s1", "s2", "target_a", "target_b"],
                                   ["a.u.", "a.u.", "rad", "rad"], ["emg", "emg", "angle", "angle"], rate=r.rate,
                                   labels=r.labels, metadata={"file": r.metadata["file"]}))
    out = Recording.concatenate(parts)
    scale = calib.metadata["emg_scale"] if calib is not None else np.percentile(np.abs(out.data[:, :2]), 99, axis=0)
    out.data[:, :2] /= scale
    out.metadata.update({"emg_scale": scale, "joints": ("elbow", "wrist_flexion"), "source": "myo_readings"})
    return out


def simulated_session(seconds: float, seed: int) -> Recording:
    s = session_2011(seconds, seed=seed)
    data = np.stack([s.channel("s1"), s.channel("s2"), s.channel("elbow_target"), s.channel("wrist_target")], axis=1)
    return Recording(data, ["s1", "s2", "target_a", "target_b"], ["a.u.", "a.u.", "rad", "rad"],
                     ["emg", "emg", "angle", "angle"], rate=s.rate, labels=s.labels,
                     metadata={"joints": ("elbow", "wrist_flexion"), "source": "simulated 2011 subject", "seed": seed})


# ---------------------------------------------------------------------------- learning
class Task2011:
    """The arm, the two controlled joints and their targets over a session (cycled)."""

    def __init__(self, session: Recording, s_range: float = 1.2) -> None:
        self.session = session
        self.arm = SmartArm(dt=1.0 / session.rate)
        self.joints = [self.arm.index(n) for n in session.metadata["joints"]]
        self.s = session.data[:, :2]
        self.targets = session.data[:, 2:4]
        self.s_range = s_range

    def tiles(self) -> TileCoder:
        """The paper's tile coder (:func:`~myolearn.experiments.presets.pilarski2011.coder_2011`) over this
        session's two joints (their Smart Arm limits) and s1, s2."""
        return coder_2011(joint_ranges_2011(self.session.metadata["joints"]), self.s_range)

    def obs(self, k: int) -> np.ndarray:
        p = self.arm.servo.position
        return np.array([p[self.joints[0]], p[self.joints[1]], self.s[k, 0], self.s[k, 1]])

    def angles(self) -> np.ndarray:
        return self.arm.servo.position[self.joints]

    def move(self, units_a: float, units_b: float) -> None:
        self.arm.command_joints(self.joints, (units_a, units_b))


def train(cfg: Config2011, task: Task2011, ac: ActorCritic, steps: int, reward: str, seed: int,
          trace_decay: float, record: int = 2000, progress=None) -> dict[str, Any]:
    """Staged training for ``steps`` steps; returns the rewards and mu/sigma at the start and the end."""
    goal = GoalReward()
    trainer = SimulatedTrainer(dt=task.arm.dt, seed=seed)
    trace = HumanRewardTrace(trace_decay)
    T = len(task.s)
    task.arm.reset()
    ac.learning, ac.greedy = True, False
    a = ac.start(task.obs(0))
    rewards = np.zeros(steps)
    mu_sig = {"start": np.zeros((record, 4)), "end": np.zeros((record, 4))}
    presses = 0
    for k in range(steps):
        stage = 0 if k < cfg.stage_steps else (1 if k < 2 * cfg.stage_steps else 2)
        ac.freeze_actor(0, stage == 1)  # stage 0: joint a learns, b follows; stage 1: the reverse
        ac.freeze_actor(1, stage == 0)
        row = k % T
        tg = task.targets[row]
        ang = task.angles()
        ua = a[0] if stage != 1 else follow_2011(ang[0], tg[0])
        ub = a[1] if stage != 0 else follow_2011(ang[1], tg[1])
        task.move(ua, ub)
        nrow = (row + 1) % T
        ang = task.angles()
        if reward == "goal":
            r = goal(ang, task.targets[nrow])
        else:
            rh = trainer(ang, task.targets[nrow])
            presses += rh != 0
            r = trace(rh)
        rewards[k] = r
        a = ac.step(r, task.obs(nrow))
        if k < record:
            mu_sig["start"][k] = [*ac.mu, *ac.sigma]
        elif k >= steps - record:
            mu_sig["end"][k - steps + record] = [*ac.mu, *ac.sigma]
        if progress is not None and k % 5000 == 0:
            progress(5000)
    ac.freeze_actor(0, False)
    ac.freeze_actor(1, False)
    return {"rewards": rewards, "mu_sigma": mu_sig, "presses": int(presses)}


def evaluate(task: Task2011, ac: ActorCritic, greedy: bool = False) -> dict[str, Any]:
    """Run the frozen policy once through the session; time each joint spends within 0.1 rad of its target."""
    ac.learning, ac.greedy = False, greedy
    task.arm.reset()
    T = len(task.s)
    ang = np.zeros((T, 2))
    a = ac.start(task.obs(0))
    for k in range(T):
        task.move(a[0], a[1])
        ang[k] = task.angles()
        a = ac.step(0.0, task.obs((k + 1) % T))
    tg = np.roll(task.targets, -1, axis=0)
    on = np.abs(ang - tg) <= 0.1
    ac.learning, ac.greedy = True, False
    return {"angles": ang, "targets": tg, "on_target": on.mean(axis=0).tolist(), "both": float(on.all(axis=1).mean())}


def still_arm(task: Task2011) -> dict[str, Any]:
    """The baseline: an arm that never moves from its rest pose."""
    task.arm.reset()
    ang = np.tile(task.angles(), (len(task.s), 1))
    tg = np.roll(task.targets, -1, axis=0)
    on = np.abs(ang - tg) <= 0.1
    return {"on_target": on.mean(axis=0).tolist(), "both": float(on.all(axis=1).mean())}


# ---------------------------------------------------------------------------- the replication's steps
#: run -> (reward, steps, the human reward's trace decay)
def _runs(cfg: Config2011) -> dict[str, tuple[str, int, float]]:
    return {"goal": ("goal", cfg.goal_steps, cfg.trace_decay), "human": ("human", cfg.human_steps, cfg.trace_decay),
            "human_long_trace": ("human", cfg.human_steps, cfg.long_trace_decay)}


@dataclass
class Results2011:
    """What :meth:`Pilarski2011.simulate` gives: the two sessions and, per run, each trial's training
    (rewards, mu/sigma, presses) and evaluations (training data, test data, test data greedily)."""

    train: Recording
    test: Recording
    runs: dict[str, list[dict[str, Any]]]


def sessions(cfg: Config2011, seed: Callable[[int, int], int]) -> tuple[Recording, Recording]:
    """The training and the test session: the real recordings of ``cfg.data`` (``cfg.dataset``), else two
    simulated sessions seeded ``seed(0, 1)`` and ``seed(0, 2)`` (the run's, shared by its trials)."""
    if cfg.data and cfg.dataset == "dymnz":
        folder = Path(cfg.data) / "dymnz_wrist"
        train_rec = dymnz_session([folder / f"raw_S2WA_10_{cfg.movement}_{i}.txt" for i in (1, 2)])
        return train_rec, dymnz_session([folder / f"raw_S2WA_10_{cfg.movement}_3.txt"], calib=train_rec)
    if cfg.data and cfg.dataset == "myo_readings":
        root = Path(cfg.data) / "myo_readings" / "_readings_right_hand"
        train_rec = myo_session([root / "12345-1", root / "12345-2"])
        return train_rec, myo_session([root / "12345-3"], calib=train_rec)
    return simulated_session(cfg.session_s, seed(0, 1)), simulated_session(cfg.session_s, seed(0, 2))


class Pilarski2011(Replication[Config2011]):
    """The 2011 protocol (see the module docstring). Seeds: trial k's learner ``seed(k)``, its simulated
    trainer ``seed(k, 17)``; the simulated sessions ``seed(0, 1)`` (training) and ``seed(0, 2)`` (test)."""

    name = "pilarski2011"
    title = "Pilarski et al. 2011: actor-critic control of a simulated Smart Arm from EMG"
    config = Config2011
    notes = [
        "Traces decay by gamma lambda (0.297 per step); the paper prints lambda alone (0.3): no practical difference.",
        "The test runs the learned stochastic policy (the paper does not say it acts greedily); the greedy policy's "
        "on-target fractions are in the table too.",
        "Staged training: joint a learns alone for the first stage while joint b is driven to its target, then the "
        "reverse, then both learn (the paper: 'each trained in isolation for 100k time steps').",
        "The 2011 subject, its activities and EMG are simulated (see README) unless --data is given (dymnz wrist).",
        "The paper's trace decay 0.01 vanishes within two 5 ms steps, far short of a human's reaction time: the run "
        "with 0.995 (a 1 s time constant) shows what a longer trace changes.",
    ]

    def work(self, cfg: Config2011) -> int:
        """Training steps, over every run and trial."""
        return cfg.trials * sum(v[1] for v in _runs(cfg).values())

    def simulate(self, run: Run[Config2011]) -> Results2011:
        """Each trial trains the goal, human and long-trace runs from fresh learners, saves each (after
        training, before the evaluation) and evaluates it on the training and the test session."""
        cfg = run.cfg
        train_rec, test_rec = sessions(cfg, run.seed)
        runs = _runs(cfg)
        results: dict[str, list] = {k: [] for k in runs}
        joints = train_rec.metadata["joints"]
        files = {v[0]: (k, v[1]) for k, v in CHECKPOINTS_2011.items()}
        for trial in range(cfg.trials):
            for key, (reward, steps, decay) in runs.items():
                task = Task2011(train_rec)
                ac = learner_2011(cfg, task.tiles(), seed=run.seed(trial))
                tr = train(cfg, task, ac, steps, reward, seed=run.seed(trial, 17), trace_decay=decay,
                           progress=run.progress)
                file, preset = files[key]
                # the live preset's learner when the joints are its own (elbow, wrist flexion); dymnz's are not
                preset = preset if tuple(joints) == JOINTS_2011 else None
                run.save(file, trial, {"actor_critic": ac}, {
                    "preset": preset, "run": key, "trial": trial + 1, "reward": reward, "steps": steps,
                    "trace_decay": decay, "joints": list(joints), "data": train_rec.metadata["source"]}, run=key)
                test_task = Task2011(test_rec)
                test_task.s = test_rec.data[:, :2]
                results[key].append({"train": tr, "train_eval": evaluate(task, ac), "test": evaluate(test_task, ac),
                                     "test_greedy": evaluate(test_task, ac, greedy=True)})
        return Results2011(train_rec, test_rec, results)

    def describe(self, cfg: Config2011, results: Results2011) -> str:
        return ("Online human training of a myoelectric prosthesis controller via actor-critic reinforcement "
                f"learning (ICORR 2011); data: {results.train.metadata['source']}.")

    def analyse(self, cfg: Config2011, results: Results2011) -> dict[str, Any]:
        """Per run, the mean over trials of the test's and the training's on-target fractions, the final
        reward, the presses and sigma at the start and the end; the still arm's; the claims."""
        base = still_arm(Task2011(results.test))
        metrics: dict[str, Any] = {"joints": list(results.train.metadata["joints"]), "still_arm_test": base,
                                   "data": results.train.metadata["source"]}
        for key, rs in results.runs.items():
            metrics[key] = {
                "test_on_target": np.mean([r["test"]["on_target"] for r in rs], axis=0).tolist(),
                "test_both": float(np.mean([r["test"]["both"] for r in rs])),
                "test_greedy_on_target": np.mean([r["test_greedy"]["on_target"] for r in rs], axis=0).tolist(),
                "train_on_target": np.mean([r["train_eval"]["on_target"] for r in rs], axis=0).tolist(),
                "final_reward_mean": float(np.mean([r["train"]["rewards"][-20000:].mean() for r in rs])),
                "presses": [r["train"]["presses"] for r in rs],
                "sigma_start": np.mean([r["train"]["mu_sigma"]["start"][:, 2:].mean(axis=0) for r in rs],
                                       axis=0).tolist(),
                "sigma_end": np.mean([r["train"]["mu_sigma"]["end"][:, 2:].mean(axis=0) for r in rs],
                                     axis=0).tolist(),
            }
        g, h, hl = metrics["goal"], metrics["human"], metrics["human_long_trace"]
        metrics["claims"] = [
            {"claim": "goal reward: on the test data the joints stay within their target regions for the majority "
                      "of the evaluation period",
             "held": all(v > 0.5 for v in g["test_on_target"]),
             "values": {"on_target": g["test_on_target"], "still_arm": base["on_target"]}},
            {"claim": "human reward: the learned policy tracks the targets for the majority of the evaluation period",
             "held": all(v > 0.5 for v in h["test_on_target"]),
             "values": {"on_target": h["test_on_target"], "still_arm": base["on_target"]}},
            {"claim": "sigma decreases over the course of learning (from sigma_c = 1023)",
             "held": all(e < s for e, s in zip(g["sigma_end"], g["sigma_start"], strict=True)),
             "values": {"start": g["sigma_start"], "end": g["sigma_end"]}},
            {"claim": "a longer human-reward trace (0.995 per step) than the paper's 0.01 changes the result "
                      "(reported, not a paper claim): held means it tracks better",
             "held": hl["test_both"] > h["test_both"],
             "values": {"trace_0.01_both": h["test_both"], "trace_0.995_both": hl["test_both"]}},
        ]
        return metrics

    def tables(self, cfg: Config2011, metrics: dict[str, Any]) -> list[tuple[str, list[dict[str, Any]]]]:
        joints, base = metrics["joints"], metrics["still_arm_test"]
        return [("Fraction of test time within 0.1 rad of the target",
                 [{"run": k, **{f"{j}": v for j, v in zip(joints, metrics[k]["test_on_target"], strict=True)},
                   "both": metrics[k]["test_both"], "greedy": metrics[k]["test_greedy_on_target"]} for k in _runs(cfg)]
                 + [{"run": "arm that never moves", **dict(zip(joints, base["on_target"], strict=True)),
                     "both": base["both"], "greedy": ""}])]

    def figures(self, cfg: Config2011, results: Results2011, metrics: dict[str, Any], report: Any) -> None:
        import matplotlib.pyplot as plt

        joints, rate = metrics["joints"], results.train.rate
        for key, fig_no in (("goal", 5), ("human", 6)):
            r = results.runs[key][0]
            fig, axes = plt.subplots(2, 2, figsize=(12, 5), sharex=True)
            for row, (name, ev) in enumerate((("training", r["train_eval"]), ("testing", r["test"]))):
                span = min(int(60 * rate), len(ev["targets"]))  # a minute, or the whole recording
                for col in range(2):
                    ax = axes[row, col]
                    t = np.arange(span) / rate
                    tg = ev["targets"][:span, col]
                    ax.fill_between(t, tg - 0.1, tg + 0.1, color="0.85")
                    ax.plot(t, tg, color="0.35", lw=1)
                    ax.plot(t, ev["angles"][:span, col], color="#d62728" if col == 0 else "#1f77b4", lw=1)
                    ax.set_title(f"{joints[col]} ({name})", fontsize=9)
            axes[1, 0].set_xlabel("time (s)")
            axes[0, 0].set_ylabel("angle (rad)")
            report.figure(fig, f"tracking_{key}", f"Like Fig. {fig_no}: joint angles (colour), mean target (dark "
                          f"grey) and target region (light grey) after {key} reward training, on training and "
                          "testing data.")
        r = results.runs["human"][0]["train"]["mu_sigma"]
        fig, axes = plt.subplots(2, 2, figsize=(12, 5))
        t = np.arange(len(r["start"])) * 0.005
        for col, phase in enumerate(("start", "end")):
            axes[0, col].plot(t, r[phase][:, 0], color="#1f77b4", lw=0.8, label=f"mu {joints[0]}")
            axes[0, col].plot(t, r[phase][:, 1], color="#17becf", lw=0.8, label=f"mu {joints[1]}")
            axes[1, col].plot(t, r[phase][:, 2], color="#d62728", lw=0.8, label=f"sigma {joints[0]}")
            axes[1, col].plot(t, r[phase][:, 3], color="#ff9896", lw=0.8, label=f"sigma {joints[1]}")
            axes[0, col].set_title(f"{phase} of learning", fontsize=9)
            axes[1, col].set_xlabel("time (s)")
        axes[0, 0].legend(fontsize=7)
        axes[1, 0].legend(fontsize=7)
        report.figure(fig, "mu_sigma", "Like Fig. 7: mu (top) and sigma (bottom) at the start and the end of "
                      "human-reward training.")

    def summary(self, cfg: Config2011, metrics: dict[str, Any]) -> list[str]:
        joints, base = metrics["joints"], metrics["still_arm_test"]
        return ([f"{'run':18s} " + " ".join(f"{j:>15s}" for j in joints) + f" {'both':>6s}"]
                + [f"{k:18s} " + " ".join(f"{v:15.2f}" for v in metrics[k]["test_on_target"])
                   + f" {metrics[k]['test_both']:6.2f}" for k in _runs(cfg)]
                + [f"{'arm never moves':18s} " + " ".join(f"{v:15.2f}" for v in base["on_target"])
                   + f" {base['both']:6.2f}"])


REPLICATION = Pilarski2011()
#: ``run_2011(cfg, out, progress=True, echo=print)``: :meth:`Pilarski2011.run` (the driver's template)
run_2011 = REPLICATION.run
