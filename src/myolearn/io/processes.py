"""Helper processes that run beside a real-time loop: the recorder's writer, the camera, the console's server."""

from __future__ import annotations

import os

__all__ = ["lower_priority"]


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
