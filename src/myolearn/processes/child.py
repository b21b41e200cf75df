"""In a helper process: run below the real-time loop, on other CPUs, and end with the parent."""

from __future__ import annotations

import os
import signal
from collections.abc import Iterable

__all__ = ["lower_priority", "run_on", "die_with_parent", "set_name"]

_PR_SET_PDEATHSIG = 1
_PR_SET_NAME = 15


def _prctl(option: int, value: int | bytes) -> bool:
    """Linux ``prctl(option, value)``; False where there is none or it is refused."""
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        return libc.prctl(option, value, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def lower_priority(priority: str | int) -> None:
    """Run the calling process below the real-time loop.

    ``"idle"``: Linux SCHED_IDLE (it runs only when a core is otherwise idle
    and never preempts the loop; nice 19 where there is no SCHED_IDLE), or a
    nice increment (0-19). Refusals are ignored: the process then runs at
    its inherited priority.
    """
    if priority == "idle":
        try:
            os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
            return
        except (AttributeError, OSError):
            priority = 19
    try:
        os.nice(int(priority))
    except OSError:
        pass


def run_on(cpus: Iterable[int] | None) -> None:
    """Run the calling process on ``cpus`` only (Linux ``sched_setaffinity``; None: leave it as it is).

    Raises OSError (or ValueError for an empty set) when the CPUs cannot be had: the caller decides
    whether a helper may run elsewhere.
    """
    if cpus is None:
        return
    want = {int(c) for c in cpus}
    if not want:
        raise ValueError("run_on: no CPUs given (None leaves the affinity as it is)")
    os.sched_setaffinity(0, want)


def die_with_parent(parent: int) -> None:
    """Linux: be killed (SIGKILL) when the parent ``parent`` (its pid) ends, however it ends.

    ``PR_SET_PDEATHSIG`` fires when the parent's *thread* that started this process ends: start helpers
    that use it from a thread that lives as long as they should (the main one). A parent that ended
    before the call (the race the signal cannot cover) is seen by ``getppid``: the process exits at once
    (status 1). Elsewhere the call does nothing beyond that check.
    """
    _prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL))
    if os.getppid() != parent:  # it ended before the line above
        os._exit(1)


def set_name(name: str) -> None:
    """The calling process's name as ``ps``, ``top`` and ``/proc/PID/comm`` show it (Linux; 15 bytes kept)."""
    _prctl(_PR_SET_NAME, name.encode()[:15])
