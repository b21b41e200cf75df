"""The papers' systems as presets: each paper's parts defined once, for the replications, benchmarks and live.

==================================  ======  ==========  =========  ===========================================
preset                              rate    arm         reward     controller
==================================  ======  ==========  =========  ===========================================
``pilarski2011/goal``               200 Hz  Smart Arm   goal       actor-critic, staged (elbow, wrist, both)
``pilarski2011/human``              200 Hz  Smart Arm   human      the same, trained by key presses
``pilarski2013/direct-w-reactive``  30 Hz   2013 arm    error      ``10 (target - wrist)``
``pilarski2013/direct-w-predictive``  30 Hz  2013 arm   error      ``10 (P_w* (1 - gamma) - wrist)``
``pilarski2013/full-reactive-acrl``   30 Hz  2013 arm   error      ACRL on the arm and EMG
``pilarski2013/eh-predictive-acrl``   30 Hz  2013 arm   error      ACRL on P_elbow, P_hand and the wrist
``pilarski2013/w-predictive-acrl``    30 Hz  2013 arm   error      ACRL on P_wrist and the wrist
``vasan2017/lfd``                   100 Hz  Bento Arm   none       three GVFs from EMG, elbow and the camera
==================================  ======  ==========  =========  ===========================================

Each family module (:mod:`.pilarski2011`, :mod:`.pilarski2013`,
:mod:`.vasan2017`) holds the paper's parameter models, its tile coders and
learners, and ``learners(cfg)`` / ``live_parts(preset, cfg, source,
learners)`` for a live session.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from . import pilarski2011, pilarski2013, vasan2017

__all__ = ["Preset", "PRESETS", "preset", "FAMILIES"]

FAMILIES = {"pilarski2011": pilarski2011, "pilarski2013": pilarski2013, "vasan2017": vasan2017}


@dataclass(frozen=True)
class Preset:
    """One paper's system, ready to run live.

    ``arm`` is the simulated arm model it runs on by default; ``emg`` the
    names of the EMG features its controller reads and ``pairs`` the
    default channel pairs that give them from raw EMG.
    """

    name: str
    family: str
    title: str
    rate: float
    arm: str
    reward: str
    emg: tuple[str, ...]
    pairs: tuple[tuple[int, int], ...]
    controller: str = ""
    sees: str = ""

    @property
    def module(self) -> Any:
        return FAMILIES[self.family]

    def learners(self, cfg) -> dict[str, Any]:
        """The preset's fresh learners, by name (what a checkpoint of this preset holds)."""
        if self.family == "pilarski2013":
            return self.module.learners(cfg, self.controller)
        return self.module.learners(cfg)

    def coders(self, cfg) -> dict[str, Any]:
        """The tile coders of learners that do not hold their own (Hordes), as configs by learner name."""
        return self.module.coders(cfg)

    def live_parts(self, cfg, source, learned: dict[str, Any]):
        """(source, task, reward, controller) of a live session; ``source`` None: the simulated subject."""
        return self.module.live_parts(self, cfg, source, learned)


_P2011 = dict(family="pilarski2011", rate=200.0, arm="smart_arm", emg=("s1", "s2"), pairs=((0, 1), (2, 3)))
_P2013 = dict(
    family="pilarski2013", rate=30.0, arm="arm2013", reward="error", emg=("ch12", "ch34"), pairs=((0, 1), (2, 3))
)

PRESETS: dict[str, Preset] = {
    p.name: p
    for p in (
        Preset(
            "pilarski2011/goal",
            title="Pilarski et al. 2011: actor-critic control of the Smart Arm, goal reward",
            reward="goal",
            sees="the arm learning to track the cued poses (reach, relax, retract, 10 s each)",
            **_P2011,
        ),
        Preset(
            "pilarski2011/human",
            title="Pilarski et al. 2011: actor-critic control trained by key presses",
            reward="human",
            sees="the arm and the target pose; +/- presses train it",
            **_P2011,
        ),
        *(
            Preset(
                f"pilarski2013/{slug}",
                title=f"Pilarski, Dick and Sutton 2013: {name} wrist control",
                controller=name,
                sees="the user's elbow and hand moving, the wrist following its target; predictions against their "
                "signals",
                **_P2013,
            )
            for slug, name in pilarski2013.CONTROLLER_SLUGS.items()
        ),
        Preset(
            "vasan2017/lfd",
            family="vasan2017",
            title="Vasan and Pilarski: context-aware learning from demonstration",
            rate=100.0,
            arm="bento",
            reward="none",
            emg=("emg_diff",),
            pairs=((0, 1),),
            sees="the demonstrated wrist and hand angles and the GVFs' 1 s predictions of them, per object",
        ),
    )
}


def preset(name: str) -> Preset:
    """The preset called ``name`` (ValueError listing the names otherwise)."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown preset {name!r}; the presets are: {', '.join(PRESETS)}") from None
