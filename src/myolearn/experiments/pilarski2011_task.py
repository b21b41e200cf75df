"""The 2011 protocol's learning steps: the task (the Smart Arm over a session), the staged training and the
evaluation of a frozen policy, and the still arm it is compared with (:mod:`~myolearn.experiments.pilarski2011`
runs them; :mod:`~myolearn.experiments.human_reward` too)."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from ..arms import SmartArm
from ..control import GoalReward, HumanRewardTrace
from ..control.trainer import SimulatedTrainer
from ..features import TileCoder
from ..io import Recording
from ..learn import ActorCritic
from .human_reward import sigma_by_activity
from .pilarski2011_data import ACTIVITY_NAMES
from .presets.pilarski2011 import coder_2011, follow_2011, joint_ranges_2011

if TYPE_CHECKING:
    from .pilarski2011 import Config2011, Results2011

__all__ = [
    "ACTIVITY_WINDOW",
    "Task2011",
    "train",
    "evaluate",
    "still_arm",
    "data_info",
    "run_metrics",
    "participant_metrics",
]

#: steps at the end of training whose sigma is averaged per activity (60 s: six 10 s cued activities)
ACTIVITY_WINDOW = 12_000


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


def train(
    cfg: Config2011,
    task: Task2011,
    ac: ActorCritic,
    steps: int,
    reward: str,
    seed: int,
    trace_decay: float,
    record: int = 2000,
    progress=None,
    trainer: Callable[[np.ndarray, np.ndarray], float] | None = None,
) -> dict[str, Any]:
    """Staged training for ``steps`` steps; returns the rewards, mu/sigma over the first and the last
    ``min(record, steps)`` steps (``"start"``, ``"end"``: they overlap when ``steps < 2 record``) and the
    presses.

    ``reward``: ``"goal"`` or ``"human"``; a human reward comes from ``trainer`` (called with the joint
    angles and targets in rad, returning a press or 0), by default the :class:`SimulatedTrainer` seeded
    ``seed``, through the trace ``trace_decay`` per step.
    """
    goal = GoalReward()
    if trainer is None:
        trainer = SimulatedTrainer(dt=task.arm.dt, seed=seed)
    trace = HumanRewardTrace(trace_decay)
    record = min(record, steps)
    T = len(task.s)
    task.arm.reset()
    ac.learning, ac.greedy = True, False
    a = ac.start(task.obs(0))
    rewards = np.zeros(steps)
    window = min(ACTIVITY_WINDOW, steps)
    mu_sig = {
        "start": np.zeros((record, 4)),
        "end": np.zeros((record, 4)),
        "end_rows": (np.arange(steps - record, steps) + 1) % T,  # the row each end state is of
        "window_sigma": np.zeros((window, 2)),
        "window_rows": (np.arange(steps - window, steps) + 1) % T,
    }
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
        if k >= steps - record:  # not elif: with steps < 2 record the two windows overlap
            mu_sig["end"][k - steps + record] = [*ac.mu, *ac.sigma]
        if k >= steps - window:
            mu_sig["window_sigma"][k - steps + window] = ac.sigma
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


def data_info(rec: Recording) -> dict[str, Any]:
    """What the metrics record of the data read: the participant, the electrode pairs and the smoothing."""
    return {k: rec.metadata[k] for k in ("participant", "pairs", "tau") if k in rec.metadata}


def run_metrics(runs: dict[str, list[dict[str, Any]]], train_rec: Recording) -> dict[str, Any]:
    """Per run, the mean over trials of the test's and the training's on-target fractions, the final reward,
    the presses, sigma at the start and the end (AX-12 units) and sigma per activity (the first trial's)."""
    out = {}
    for key, rs in runs.items():
        out[key] = {
            "test_on_target": np.mean([r["test"]["on_target"] for r in rs], axis=0).tolist(),
            "test_both": float(np.mean([r["test"]["both"] for r in rs])),
            "test_greedy_on_target": np.mean([r["test_greedy"]["on_target"] for r in rs], axis=0).tolist(),
            "train_on_target": np.mean([r["train_eval"]["on_target"] for r in rs], axis=0).tolist(),
            "final_reward_mean": float(np.mean([r["train"]["rewards"][-20000:].mean() for r in rs])),
            "presses": [r["train"]["presses"] for r in rs],
            "sigma_start": np.mean([r["train"]["mu_sigma"]["start"][:, 2:].mean(axis=0) for r in rs], axis=0).tolist(),
            "sigma_end": np.mean([r["train"]["mu_sigma"]["end"][:, 2:].mean(axis=0) for r in rs], axis=0).tolist(),
            "sigma_by_activity": sigma_by_activity(
                rs[0]["train"]["mu_sigma"], train_rec.labels, ACTIVITY_NAMES.get(train_rec.metadata["source"], {})
            ),
        }
    return out


def participant_metrics(metrics: dict[str, Any], results: Results2011) -> dict[str, Any]:
    """Per participant, the goal and human runs' test on-target fractions, the still arm's and the pairs;
    their median and interquartile range over participants."""
    rows = {
        metrics.get("participant", "first"): {
            "goal": metrics["goal"]["test_on_target"],
            "goal_both": metrics["goal"]["test_both"],
            "human": metrics["human"]["test_on_target"],
            "still_arm": metrics["still_arm_test"]["on_target"],
            "pairs": metrics.get("pairs"),
        }
    }
    for p, (tr, te, runs) in (results.others or {}).items():
        m = run_metrics(runs, tr)
        rows[p] = {
            "goal": m["goal"]["test_on_target"],
            "goal_both": m["goal"]["test_both"],
            "human": m["human"]["test_on_target"],
            "still_arm": still_arm(Task2011(te))["on_target"],
            "pairs": tr.metadata.get("pairs"),
        }
    stats = {}
    for k in ("goal", "goal_both", "human", "still_arm"):
        v = np.array([r[k] for r in rows.values()], dtype=float)
        q1, med, q3 = np.percentile(v, [25, 50, 75], axis=0)
        stats[k] = {
            "median": np.atleast_1d(med).tolist(),
            "iqr": [np.atleast_1d(q1).tolist(), np.atleast_1d(q3).tolist()],
        }
    return {"by_participant": rows, "stats": stats}
