"""What Vasan and Pilarski declare to the registry (:class:`~myolearn.papers.base.Paper`)."""

from __future__ import annotations

from typing import Any

from ..base import Paper, Preset

__all__ = ["Vasan2017"]


class Vasan2017(Paper):
    """Three GVFs predict the demonstrated wrist and hand from EMG, the elbow and the camera's colour class."""

    name = "vasan2017"
    title = "Vasan and Pilarski: context-aware learning from demonstration"
    replication_module = f"{__package__}.replication"
    rewards = ("none",)

    @property
    def presets(self) -> tuple[Preset, ...]:
        return (
            Preset(
                "vasan2017/lfd",
                paper="vasan2017",
                title="Vasan and Pilarski: context-aware learning from demonstration",
                rate=100.0,
                arm="bento",
                reward="none",
                emg=("emg_diff",),
                pairs=((0, 1),),
                sees="the demonstrated wrist and hand angles and the GVFs' 1 s predictions of them, per object",
            ),
        )

    @property
    def controller_options(self):
        from .system import ControllerVasanOptions

        return ControllerVasanOptions

    def learners(self, preset: Preset, cfg) -> dict[str, Any]:
        from .system import learners

        return learners(cfg)

    def coders(self, cfg) -> dict[str, Any]:
        from .system import coders

        return coders(cfg)

    def live_parts(self, preset: Preset, cfg, source, learned: dict[str, Any]):
        from .live import live_parts

        return live_parts(preset, cfg, source, learned)
