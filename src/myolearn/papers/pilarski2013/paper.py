"""What Pilarski, Dick and Sutton 2013 declares to the registry (:class:`~myolearn.papers.base.Paper`)."""

from __future__ import annotations

from typing import Any

from ..base import Paper, Preset
from .names import CONTROLLER_SLUGS

__all__ = ["Pilarski2013"]


class Pilarski2013(Paper):
    """Predictions of the elbow, hand and wrist feed five wrist controllers (one preset each)."""

    name = "pilarski2013"
    title = "Pilarski, Dick and Sutton 2013: real-time prediction learning for the simultaneous actuation of joints"
    replication_module = f"{__package__}.replication"
    rewards = ("error",)

    @property
    def presets(self) -> tuple[Preset, ...]:
        return tuple(
            Preset(
                f"pilarski2013/{slug}",
                paper="pilarski2013",
                title=f"Pilarski, Dick and Sutton 2013: {name} wrist control",
                rate=30.0,
                arm="arm2013",
                reward="error",
                emg=("ch12", "ch34"),
                pairs=((0, 1), (2, 3)),
                controller=name,
                sees="the user's elbow and hand moving, the wrist following its target; predictions against their "
                "signals",
            )
            for slug, name in CONTROLLER_SLUGS.items()
        )

    @property
    def controller_options(self):
        from .system import Controller2013Options

        return Controller2013Options

    def learners(self, preset: Preset, cfg) -> dict[str, Any]:
        from .system import learners

        return learners(cfg, preset.controller)

    def coders(self, cfg) -> dict[str, Any]:
        from .system import coders

        return coders(cfg)

    def live_parts(self, preset: Preset, cfg, source, learned: dict[str, Any]):
        from .system import live_parts

        return live_parts(preset, cfg, source, learned)
