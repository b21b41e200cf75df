"""Pilarski et al. 2011, defined once: the tile coder, the actor-critic, the staged training, the live parts.

The paper's numbers (Sec. II-B, III): the state ``(theta_e, theta_w, s1,
s2)`` tiled by 25 offset tilings at each of N = 5, 8, 12, 20 plus a bias
unit (4,636,426 features, m = 101 active); alpha_v = 0.1/m, alpha_w =
0.01/m, gamma = 0.99, lambda = 0.3, sigma_c = 1023, sigma >= 1; actions are
AX-12 speed commands in [-1023, 1023]; each joint first trains in isolation
(100k steps) while "the other joint was actuated through the range of
desired motions", then both; goal reward +1 within 0.1 rad of both targets,
else -0.5; human reward +/-0.5 per key press through ``r_{t+1} = 0.01 r_t +
r_h``. The replication (:mod:`myolearn.papers.pilarski2011.replication`), the
benchmarks and the live presets ``pilarski2011/goal`` and
``pilarski2011/human`` all build them here.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field

from ...arms import AX12_RAD_PER_S_PER_UNIT, SmartArm
from ...config import ConfigModel
from ...control import ACTIVITIES_2011
from ...features import TileCoder, Tiling
from ...learn import ActorCritic

__all__ = [
    "AC2011Params",
    "Controller2011Options",
    "coder_2011",
    "learner_2011",
    "follow_2011",
    "POSES_2011",
    "JOINTS_2011",
    "STAGES_2011",
    "joint_ranges_2011",
]

#: the two joints the 2011 learner moves, in its action order
JOINTS_2011 = ("elbow", "wrist_flexion")
#: staged training: stage -> the joints that learn (the others follow their targets)
STAGES_2011 = {"elbow": ("elbow",), "wrist": ("wrist_flexion",), "both": JOINTS_2011}
#: each cued activity's target pose (rad)
POSES_2011 = {name: dict(zip(JOINTS_2011, pose, strict=True)) for name, (pose, _) in ACTIVITIES_2011.items()}


class AC2011Params(ConfigModel):
    """The 2011 actor-critic's parameters (the paper's values by default); step sizes are per active feature."""

    alpha_v: float = Field(0.1, gt=0, description="critic step size x m")
    alpha_w: float = Field(0.01, gt=0, description="actor step size x m")
    gamma: float = Field(0.99, ge=0, le=1)
    lambda_: float = Field(0.3, ge=0, le=1)
    sigma_c: float = Field(1023.0, gt=0, description="initial sigma (AX-12 units)")
    sigma_min: float = Field(1.0, ge=0, description="lower bound on sigma (AX-12 units)")


def joint_ranges_2011(joints: Sequence[str] = JOINTS_2011) -> list[tuple[float, float]]:
    """The Smart Arm's limits (rad) of the learner's joints: the tile coder's ranges of the joint inputs."""
    arm = SmartArm()
    return [tuple(float(v) for v in arm.limits[arm.index(j)]) for j in joints]


def coder_2011(
    ranges: Sequence[tuple[float, float]] | None = None,
    s_range: float = 1.2,
    memory_size: int | None = None,
    emg_ranges: Sequence[tuple[float, float]] | None = None,
) -> TileCoder:
    """The paper's tile coder over (joint a, joint b, s1, s2): 25 tilings at N = 5, 8, 12, 20 and a bias.

    ``ranges``: the two joints' ranges (default: the Smart Arm's elbow and
    wrist flexion limits); the EMG inputs span ``[-s_range, s_range]``, or
    ``emg_ranges``.
    """
    joints = list(ranges) if ranges is not None else joint_ranges_2011()
    emg = list(emg_ranges) if emg_ranges is not None else [(-s_range, s_range)] * 2
    return TileCoder([*joints, *emg], [Tiling((0, 1, 2, 3), n, 25) for n in (5, 8, 12, 20)], memory_size=memory_size)


def learner_2011(params: AC2011Params, tiles: TileCoder, seed: int = 0, prefault: bool = False) -> ActorCritic:
    """The paper's actor-critic: accumulating critic trace, mean update (a - mu) x, sigma update
    [(a - mu)^2 / sigma^2 - 1] x, actions in [-1023, 1023] AX-12 units."""
    m = tiles.n_active
    return ActorCritic(
        tiles,
        2,
        alpha_v=params.alpha_v / m,
        alpha_mu=params.alpha_w / m,
        gamma=params.gamma,
        lambda_v=params.lambda_,
        lambda_w=params.lambda_,
        critic_trace="accumulating",
        mean_update="paper",
        sigma_update="pilarski2011",
        sigma_c=params.sigma_c,
        sigma_min=params.sigma_min,
        action_low=-1023.0,
        action_high=1023.0,
        seed=seed,
        prefault=prefault,
    )


def follow_2011(angle: float, target: float) -> float:
    """A joint "actuated through the range of desired motions" while the other learns: a proportional
    drive to its target, 20 /s of the error, in AX-12 units (cropped to [-1023, 1023])."""
    return float(np.clip(20.0 * (target - angle) / AX12_RAD_PER_S_PER_UNIT, -1023, 1023))


class Controller2011Options(ConfigModel):
    """The 2011 live controller: the actor-critic, its staged training and where it starts from."""

    kind: Literal["pilarski2011"] = "pilarski2011"
    checkpoint: Path | None = Field(None, description="start from this checkpoint (an ActorCritic of this preset)")
    learn: bool = Field(True, description="false: act with what was learned, learning off")
    seed: int = Field(0, ge=0)
    stage: Literal["elbow", "wrist", "both"] = Field(
        "both", description="which joint learns (the other follows its target); switchable while running"
    )
    learner: AC2011Params = AC2011Params()


# ---------------------------------------------------------------------------- live
def simulated_source(rate: float, seed: int, minutes: float):
    """The simulated 2011 subject (:func:`~myolearn.control.session_2011`) as a live source, cycled."""
    from ...control import session_2011
    from ...runtime.live.base import StreamSpec
    from ...runtime.live.sources import ArraySource

    s = session_2011(minutes * 60.0, dt=1.0 / rate, seed=seed)
    names = {0: "relax", 1: "reach", 2: "retract"}  # session_2011's labels
    activities = tuple(names[k] for k in sorted(names))
    return ArraySource(
        (
            StreamSpec("emg", ("s1", "s2"), "a.u.", description="s1 = BI - TRI, s2 = WF - WE (smoothed MAV)"),
            StreamSpec("targets", JOINTS_2011, "rad", description="the cued activity's pose"),
        ),
        {
            "emg": s.data[:, [s.index("s1"), s.index("s2")]],
            "targets": s.data[:, [s.index("elbow_target"), s.index("wrist_target")]],
        },
        rate,
        activity=s.labels,
        activities=activities,
        info={"subject": "simulated 2011 subject", "seed": seed, "minutes": minutes},
    )


def learners(cfg) -> dict[str, ActorCritic]:
    """The preset's fresh learner (``cfg``: a live configuration)."""
    o = cfg.controller
    return {"actor_critic": learner_2011(o.learner, coder_2011(), seed=o.seed)}


def live_parts(preset, cfg, source, learned: dict):
    """Source (simulated if None), task, reward and controller of a 2011 live session."""
    from ...control.cues import CueSchedule
    from ...control.trainer import SimulatedTrainer
    from ...runtime.live.controllers import ActorCriticController, Observation
    from ...runtime.live.rewards import GoalRewardPart, HumanRewardPart
    from ...runtime.live.tasks import CueTargets, SourceTargets

    rate = cfg.rate or preset.rate
    if source is None:
        source = simulated_source(rate, cfg.input.seed, cfg.input.minutes)
    has_targets = any(s.name == "targets" for s in source.streams)
    mode = cfg.task.source
    if mode == "recording" and not has_targets:
        raise ValueError("task.source is 'recording', but the input has no 'targets' stream")
    if mode == "recording" or (mode == "auto" and has_targets):
        task = SourceTargets("/source/targets", JOINTS_2011, source)
    else:
        task = CueTargets(CueSchedule(list(ACTIVITIES_2011), cfg.task.interval, cfg.task.seed), POSES_2011)
    rc = cfg.reward
    if rc.kind == "goal":
        reward = GoalRewardPart(JOINTS_2011, rc.tolerance, rc.hit, rc.miss)
    elif rc.kind == "human":
        trainer = SimulatedTrainer(dt=1.0 / rate, seed=rc.trainer_seed) if rc.trainer == "simulated" else None
        reward = HumanRewardPart(JOINTS_2011, rc.reward_trace_decay, rc.threshold, rc.press, trainer)
    else:
        raise ValueError(f"the 2011 presets take a 'goal' or 'human' reward, not {rc.kind!r}")
    obs = Observation(
        [
            ("/arm/joint_states", "elbow"),
            ("/arm/joint_states", "wrist_flexion"),
            ("/source/emg", "s1"),
            ("/source/emg", "s2"),
        ]
    )
    controller = ActorCriticController(
        learned["actor_critic"],
        obs,
        JOINTS_2011,
        "ax12",
        follow=follow_2011,
        stages=STAGES_2011,
        stage=cfg.controller.stage,
        info={"preset": preset.name},
    )
    controller.learning = cfg.controller.learn
    return source, task, reward, controller
