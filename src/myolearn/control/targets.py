"""Target poses of the papers' tasks.

2013 wrist target (a reading of the paper, which gives two cases): when the
user has moved both the elbow and the hand to within 0.1 rad of an endpoint,
the wrist target becomes

=================  ====================  =====================
elbow \\ hand       open (1)              closed (0)
=================  ====================  =====================
extended (low)     palm down: -1.4 rad   neutral: 0 rad
bent (high)        palm up: +1.4 rad     half up: +0.7 rad
=================  ====================  =====================

(open hand and extended elbow: palm down, as if to grab an object on a
table; open hand and bent elbow: palm up, as if passing it to someone:
the paper's two examples; the closed-hand cases are ours). Between
endpoint poses the target keeps its last value.

2011 activities (Fig. 3 is missing from the text): reach, relax and retract
as (elbow, wrist) target angles, with the BI/WE and TRI/WF muscle pairs
alternating: retract flexes the elbow (biceps) with the wrist extensors,
reach extends it (triceps) with the wrist flexors, relax activates neither.
"""

from __future__ import annotations

import numpy as np

__all__ = ["WristTarget", "ELBOW_ENDPOINTS", "HAND_ENDPOINTS", "ACTIVITIES_2011", "WRIST_TABLE"]

ELBOW_ENDPOINTS = {"extended": 0.035, "bent": 1.545}  # the 2013 arm's elbow limits (rad)
HAND_ENDPOINTS = {"closed": 0.0, "open": 1.0}
WRIST_TABLE = {("extended", "open"): -1.4, ("extended", "closed"): 0.0, ("bent", "open"): 1.4, ("bent", "closed"): 0.7}

#: name -> (elbow target, wrist target) in rad, and the active muscles (BI, TRI, WF, WE)
ACTIVITIES_2011 = {
    "reach": ((0.2, -0.6), (0.0, 1.0, 1.0, 0.0)),
    "relax": ((0.9, 0.0), (0.0, 0.0, 0.0, 0.0)),
    "retract": ((1.5, 0.6), (1.0, 0.0, 0.0, 1.0)),
}


class WristTarget:
    """The 2013 wrist target as a deterministic function of the elbow and hand history."""

    def __init__(self, tolerance: float = 0.1, initial: float = 0.0) -> None:
        self.tolerance = float(tolerance)
        self.value = float(initial)
        self.pose: tuple[str, str] | None = None

    def endpoint_pose(self, elbow: float, hand: float) -> tuple[str, str] | None:
        """The (elbow, hand) endpoint names if both joints are within tolerance of one, else None."""
        e = [k for k, v in ELBOW_ENDPOINTS.items() if abs(elbow - v) <= self.tolerance]
        h = [k for k, v in HAND_ENDPOINTS.items() if abs(hand - v) <= self.tolerance]
        return (e[0], h[0]) if e and h else None

    def __call__(self, elbow: float, hand: float) -> float:
        """Update with the current elbow and hand angles; returns the wrist target (rad)."""
        if not (np.isfinite(elbow) and np.isfinite(hand)):
            raise ValueError("WristTarget: elbow and hand must be finite")
        pose = self.endpoint_pose(elbow, hand)
        if pose is not None:
            self.pose = pose
            self.value = WRIST_TABLE[pose]
        return self.value
