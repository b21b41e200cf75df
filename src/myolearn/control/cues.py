"""Cue schedules: what a subject is asked to do, and when.

The 2011 protocol signals the subject "at ten second intervals ... to
reach, relax, or retract" (Pilarski et al. 2011, Sec. II-A);
:class:`CueSchedule` draws such a sequence: a new activity every
``interval`` seconds (a number, or a ``(low, high)`` range drawn uniformly
for each cue, as the 2013 protocol's 5-15 s), never the same activity twice
in a row, from a seeded generator. The same schedule drives the simulated
2011 subject (:func:`~myolearn.control.session_2011`), the targets of a live
session with a person, and the console's cue display, so all three agree.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Cue", "CueSchedule"]


@dataclass(frozen=True)
class Cue:
    """The activity cued now (since ``start`` s), the next one and when it comes (``next_at`` s)."""

    now: str
    index: int
    start: float
    next: str
    next_at: float

    def remaining(self, t: float) -> float:
        """Seconds until the next cue."""
        return max(0.0, self.next_at - t)


class CueSchedule:
    """A seeded sequence of activities, one every ``interval`` seconds (see the module docstring).

    Parameters
    ----------
    activities : the activity names (at least two).
    interval : seconds per cue, or a (low, high) range drawn uniformly per cue.
    seed : seed of the schedule's own generator, or a ``numpy.random.Generator`` to draw from.
    first : the first activity (default: the first drawn at random).
    """

    def __init__(
        self,
        activities: Sequence[str],
        interval: float | tuple[float, float] = 10.0,
        seed: int | np.random.Generator = 0,
        first: str | None = None,
    ) -> None:
        self.activities = tuple(str(a) for a in activities)
        if len(self.activities) < 2 or len(set(self.activities)) != len(self.activities):
            raise ValueError(f"a cue schedule needs at least two distinct activities, got {self.activities}")
        lo, hi = (interval, interval) if np.isscalar(interval) else interval
        if not 0 < float(lo) <= float(hi) < float("inf"):
            raise ValueError(f"interval must be > 0 s (or a (low, high) range), got {interval!r}")
        self.interval = (float(lo), float(hi))
        self.rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        if first is not None and first not in self.activities:
            raise ValueError(f"first activity {first!r} is not one of {self.activities}")
        start = self.activities.index(first) if first is not None else int(self.rng.integers(len(self.activities)))
        self._index = [start]
        self._start = [0.0]

    def _draw_duration(self) -> float:
        lo, hi = self.interval
        return lo if lo == hi else float(self.rng.uniform(lo, hi))

    def _extend(self, t: float, inclusive: bool = True) -> None:
        """Draw cues until one starts after ``t`` (``inclusive=False``: at or after ``t``)."""
        while self._start[-1] <= t if inclusive else self._start[-1] < t:
            current = self._index[-1]
            nxt = int(self.rng.choice([k for k in range(len(self.activities)) if k != current]))
            self._start.append(self._start[-1] + self._draw_duration())
            self._index.append(nxt)

    def at(self, t: float) -> Cue:
        """The cue in force at ``t`` seconds (t >= 0), with the next one."""
        if not t >= 0:
            raise ValueError(f"cue time must be >= 0 s, got {t}")
        self._extend(t)
        k = int(np.searchsorted(self._start, t, side="right")) - 1
        i, n = self._index[k], self._index[k + 1]
        return Cue(self.activities[i], i, self._start[k], self.activities[n], self._start[k + 1])

    def sequence(self, duration: float) -> tuple[np.ndarray, np.ndarray]:
        """Start times (s) and activity indices of every cue that begins before ``duration``.

        Draws exactly one cue per returned cue (the last draw names the cue
        that would follow), so a generator shared with other draws stays in
        a known state.
        """
        self._extend(duration, inclusive=False)
        start = np.asarray(self._start)
        keep = start < duration
        return start[keep], np.asarray(self._index)[keep]
