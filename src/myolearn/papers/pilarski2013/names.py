"""The five wrist controllers of Pilarski, Dick and Sutton 2013 (Table 1), by their names in the paper."""

from __future__ import annotations

__all__ = ["CONTROLLERS", "ACRL", "CONTROLLER_SLUGS"]

CONTROLLERS = (
    "Direct W-Reactive",
    "Direct W-Predictive",
    "Full-Reactive ACRL",
    "EH-Predictive ACRL",
    "W-Predictive ACRL",
)
#: the three that learn (actor-critic reinforcement learning)
ACRL = CONTROLLERS[2:]
#: the presets' slugs: ``"direct-w-reactive"`` -> ``"Direct W-Reactive"``
CONTROLLER_SLUGS = {c.lower().replace(" ", "-"): c for c in CONTROLLERS}
