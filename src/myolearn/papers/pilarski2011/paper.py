"""What Pilarski et al. 2011 declares to the registry (:class:`~myolearn.papers.base.Paper`)."""

from __future__ import annotations

from typing import Any

from ..base import Paper, Preset

__all__ = ["Pilarski2011"]

_COMMON = dict(paper="pilarski2011", rate=200.0, arm="smart_arm", emg=("s1", "s2"), pairs=((0, 1), (2, 3)))


class Pilarski2011(Paper):
    """The 2011 actor-critic on the Smart Arm: a goal reward, or a person's key presses."""

    name = "pilarski2011"
    title = "Pilarski et al. 2011: online human training of a myoelectric prosthesis controller via actor-critic RL"
    replication_module = f"{__package__}.replication"
    rewards = ("goal", "human")

    @property
    def presets(self) -> tuple[Preset, ...]:
        return (
            Preset(
                "pilarski2011/goal",
                title="Pilarski et al. 2011: actor-critic control of the Smart Arm, goal reward",
                reward="goal",
                sees="the arm learning to track the cued poses (reach, relax, retract, 10 s each)",
                **_COMMON,
            ),
            Preset(
                "pilarski2011/human",
                title="Pilarski et al. 2011: actor-critic control trained by key presses",
                reward="human",
                sees="the arm and the target pose; +/- presses train it",
                **_COMMON,
            ),
        )

    @property
    def controller_options(self):
        from .system import Controller2011Options

        return Controller2011Options

    def learners(self, preset: Preset, cfg) -> dict[str, Any]:
        from .system import learners

        return learners(cfg)

    def live_parts(self, preset: Preset, cfg, source, learned: dict[str, Any]):
        from .system import live_parts

        return live_parts(preset, cfg, source, learned)
