"""Pilarski et al. 2011: an actor-critic learns two joint velocities of the Smart Arm from EMG.

State ``(joint a, joint b, s1, s2)`` normalised to [0, 1] and tile-coded into
4,636,426 features (101 active); two Gaussian actors give AX-12 velocity
commands in [-1023, 1023]; alpha_v = 0.1/m, alpha_w = 0.01/m, gamma 0.99,
lambda 0.3, sigma_c = 1023, sigma >= 1; one step per 5 ms of recorded data,
cycling through the training recording. Staged training: each joint alone
for 100k steps while the other follows its target, then both. Goal reward
(+1 when both joints are within 0.1 rad of their targets, else -0.5) for
750k steps; sparse human reward (simulated trainer, +/-0.5 presses carried
by the trace ``r <- 0.01 r + r_h``) for 300k steps. Then learning is frozen
and the policy runs on an independent test recording.

Data: by default two sessions of the simulated 2011 subject (different
seeds, "recorded on different days"). With ``data``, real recordings:
``dataset="myo_readings"`` (the default) trains on sessions 1 and 2 and
tests on session 3, each gesture mapped to a target pose (:data:`MYO_POSES`;
rest and the gesture alternate every 5 s, like the paper's cued
activities); ``dataset="dymnz"`` trains on the dymnz wrist recordings
``_1`` and ``_2`` and tests on ``_3``: their two wrist angles are the
targets of the Smart Arm's wrist rotation and flexion, and the four
channels form the pairs ch1 - ch2 (pronator teres - supinator) and ch3 -
ch4 (flexor carpi radialis - extensor carpi ulnaris).

Readings (fidelity notes): traces decay by gamma lambda (see the README);
the test policy is the learned stochastic policy (the paper does not say it
acts greedily; the greedy policy's numbers are reported too); the paper's
trace decay of 0.01 is the default and a longer trace (0.995 per 5 ms step,
a time constant of 1 s) is run beside it.

The tile coder and the actor-critic are the live presets' own
(:mod:`myolearn.experiments.presets.pilarski2011`). Each trained learner is
saved, after training and before the evaluation, in the run folder's
``checkpoints/`` (:data:`CHECKPOINTS_2011`: ``goal.npz``, ``human.npz``,
``human-long-trace.npz``; later trials ``goal-trial2.npz``, ...), as the
learner ``actor_critic`` of the preset ``pilarski2011/goal`` or ``/human``:
``myolearn live --preset pilarski2011/goal`` with ``"controller":
{"checkpoint": "<run>/checkpoints/goal.npz"}`` goes on with it. A dymnz
run's learners move other joints (wrist rotation and flexion): no preset
takes them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field

from ..arms import SmartArm
from ..control import GoalReward, HumanRewardTrace, session_2011
from ..control.trainer import SimulatedTrainer
from ..features import TileCoder
from ..io import Recording, load_dymnz, load_myo_readings
from ..learn import ActorCritic
from ..signals import Smoother, differential, emg_prefilter
from . import CHECKPOINT_HEADING, ReplicationConfig, checkpoint_name, checkpoint_rows, save_learners
from .presets.pilarski2011 import JOINTS_2011, AC2011Params, coder_2011, follow_2011, joint_ranges_2011, learner_2011

__all__ = ["Config2011", "run_2011", "dymnz_session", "myo_session", "MYO_POSES", "CHECKPOINTS_2011"]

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

    @classmethod
    def quick(cls, **kw: Any) -> Config2011:
        """A shorter run: 2 min recordings, 200k goal and 150k human steps, 30k per stage (validated)."""
        return cls.load({**dict(session_s=120.0, goal_steps=200_000, human_steps=150_000, stage_steps=30_000), **kw})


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


# ---------------------------------------------------------------------------- driver
def run_2011(cfg: Config2011, out: str | Path, progress: bool = True, echo=print) -> dict[str, Any]:
    import matplotlib.pyplot as plt

    from ..report import Report

    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        tqdm = None
    if cfg.data and not Path(cfg.data).is_dir():
        raise FileNotFoundError(f"data {cfg.data}: no such folder")
    if cfg.data and cfg.dataset == "dymnz":
        folder = Path(cfg.data) / "dymnz_wrist"
        train_rec = dymnz_session([folder / f"raw_S2WA_10_{cfg.movement}_{i}.txt" for i in (1, 2)])
        test_rec = dymnz_session([folder / f"raw_S2WA_10_{cfg.movement}_3.txt"], calib=train_rec)
    elif cfg.data and cfg.dataset == "myo_readings":
        root = Path(cfg.data) / "myo_readings" / "_readings_right_hand"
        train_rec = myo_session([root / "12345-1", root / "12345-2"])
        test_rec = myo_session([root / "12345-3"], calib=train_rec)
    else:
        train_rec = simulated_session(cfg.session_s, cfg.seed * 1000 + 1)
        test_rec = simulated_session(cfg.session_s, cfg.seed * 1000 + 2)
    runs = {"goal": ("goal", cfg.goal_steps, cfg.trace_decay), "human": ("human", cfg.human_steps, cfg.trace_decay),
            "human_long_trace": ("human", cfg.human_steps, cfg.long_trace_decay)}
    total = cfg.trials * sum(v[1] for v in runs.values())
    bar = tqdm(total=total, desc="2011 training", unit="step", disable=not progress, mininterval=1.0) if tqdm else None
    results: dict[str, list] = {k: [] for k in runs}
    joints = train_rec.metadata["joints"]
    files = {v[0]: (k, v[1]) for k, v in CHECKPOINTS_2011.items()}
    saved: dict[str, Any] = {}
    for trial in range(cfg.trials):
        for key, (reward, steps, decay) in runs.items():
            task = Task2011(train_rec)
            ac = learner_2011(cfg, task.tiles(), seed=cfg.seed * 1000 + trial)
            tr = train(cfg, task, ac, steps, reward, seed=cfg.seed * 1000 + trial + 17, trace_decay=decay,
                       progress=bar.update if bar else None)
            file, preset = files[key]
            # the live preset's learner when the joints are its own (elbow, wrist flexion); dymnz's are not
            preset = preset if tuple(joints) == JOINTS_2011 else None
            name = save_learners(out, checkpoint_name(file, trial), {"actor_critic": ac}, {
                "experiment": "pilarski2011", "preset": preset, "run": key, "trial": trial + 1, "reward": reward,
                "steps": steps, "trace_decay": decay, "joints": list(joints), "data": train_rec.metadata["source"],
                "config": cfg.to_json()})
            saved[name] = {"preset": preset, "run": key, "trial": trial + 1, "learners": ["actor_critic"]}
            test_task = Task2011(test_rec)
            test_task.s = test_rec.data[:, :2]
            results[key].append({"train": tr, "train_eval": evaluate(task, ac), "test": evaluate(test_task, ac),
                                 "test_greedy": evaluate(test_task, ac, greedy=True)})
    if bar:
        bar.close()
    base = still_arm(Task2011(test_rec))
    metrics: dict[str, Any] = {"joints": list(joints), "still_arm_test": base, "data": train_rec.metadata["source"]}
    for key, rs in results.items():
        metrics[key] = {
            "test_on_target": np.mean([r["test"]["on_target"] for r in rs], axis=0).tolist(),
            "test_both": float(np.mean([r["test"]["both"] for r in rs])),
            "test_greedy_on_target": np.mean([r["test_greedy"]["on_target"] for r in rs], axis=0).tolist(),
            "train_on_target": np.mean([r["train_eval"]["on_target"] for r in rs], axis=0).tolist(),
            "final_reward_mean": float(np.mean([r["train"]["rewards"][-20000:].mean() for r in rs])),
            "presses": [r["train"]["presses"] for r in rs],
            "sigma_start": np.mean([r["train"]["mu_sigma"]["start"][:, 2:].mean(axis=0) for r in rs], axis=0).tolist(),
            "sigma_end": np.mean([r["train"]["mu_sigma"]["end"][:, 2:].mean(axis=0) for r in rs], axis=0).tolist(),
        }
    g, h, hl = metrics["goal"], metrics["human"], metrics["human_long_trace"]
    claims = [
        {"claim": "goal reward: on the test data the joints stay within their target regions for the majority of "
                  "the evaluation period",
         "held": all(v > 0.5 for v in g["test_on_target"]),
         "values": {"on_target": g["test_on_target"], "still_arm": base["on_target"]}},
        {"claim": "human reward: the learned policy tracks the targets for the majority of the evaluation period",
         "held": all(v > 0.5 for v in h["test_on_target"]),
         "values": {"on_target": h["test_on_target"], "still_arm": base["on_target"]}},
        {"claim": "sigma decreases over the course of learning (from sigma_c = 1023)",
         "held": all(e < s for e, s in zip(g["sigma_end"], g["sigma_start"], strict=True)),
         "values": {"start": g["sigma_start"], "end": g["sigma_end"]}},
        {"claim": "a longer human-reward trace (0.995 per step) than the paper's 0.01 changes the result (reported, "
                  "not a paper claim): held means it tracks better",
         "held": hl["test_both"] > h["test_both"],
         "values": {"trace_0.01_both": h["test_both"], "trace_0.995_both": hl["test_both"]}},
    ]
    metrics["claims"] = claims
    rep = Report("Pilarski et al. 2011: actor-critic control of a simulated Smart Arm from EMG", out,
                 paper="Online human training of a myoelectric prosthesis controller via actor-critic reinforcement "
                       f"learning (ICORR 2011); data: {train_rec.metadata['source']}.")
    rep.table("Fraction of test time within 0.1 rad of the target",
              [{"run": k, **{f"{j}": v for j, v in zip(joints, metrics[k]["test_on_target"], strict=True)},
                "both": metrics[k]["test_both"], "greedy": metrics[k]["test_greedy_on_target"]} for k in runs]
              + [{"run": "arm that never moves", **dict(zip(joints, base["on_target"], strict=True)),
                  "both": base["both"], "greedy": ""}])
    rep.claims(claims)
    for key, fig_no in (("goal", 5), ("human", 6)):
        r = results[key][0]
        fig, axes = plt.subplots(2, 2, figsize=(12, 5), sharex=True)
        for row, (name, ev) in enumerate((("training", r["train_eval"]), ("testing", r["test"]))):
            span = min(int(60 * train_rec.rate), len(ev["targets"]))  # a minute, or the whole recording
            for col in range(2):
                ax = axes[row, col]
                t = np.arange(span) / train_rec.rate
                tg = ev["targets"][:span, col]
                ax.fill_between(t, tg - 0.1, tg + 0.1, color="0.85")
                ax.plot(t, tg, color="0.35", lw=1)
                ax.plot(t, ev["angles"][:span, col], color="#d62728" if col == 0 else "#1f77b4", lw=1)
                ax.set_title(f"{joints[col]} ({name})", fontsize=9)
        axes[1, 0].set_xlabel("time (s)")
        axes[0, 0].set_ylabel("angle (rad)")
        rep.figure(fig, f"tracking_{key}", f"Like Fig. {fig_no}: joint angles (colour), mean target (dark grey) and "
                   f"target region (light grey) after {key} reward training, on training and testing data.")
    r = results["human"][0]["train"]["mu_sigma"]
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
    rep.figure(fig, "mu_sigma", "Like Fig. 7: mu (top) and sigma (bottom) at the start and the end of human-reward "
               "training.")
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
    metrics["checkpoints"] = saved
    rep.table(CHECKPOINT_HEADING, checkpoint_rows(saved))
    rep.write(metrics, cfg.to_json(), notes)
    echo("\n".join([f"{'run':18s} " + " ".join(f"{j:>15s}" for j in joints) + f" {'both':>6s}"] +
                   [f"{k:18s} " + " ".join(f"{v:15.2f}" for v in metrics[k]["test_on_target"]) +
                    f" {metrics[k]['test_both']:6.2f}" for k in runs] +
                   [f"{'arm never moves':18s} " + " ".join(f"{v:15.2f}" for v in base["on_target"]) +
                    f" {base['both']:6.2f}",
                    "claims: " + "; ".join(f"{'HELD' if c['held'] else 'not held'}: {c['claim'][:60]}"
                                           for c in claims)]))
    return metrics
