"""The helper-process kit: what every process myolearn starts beside its own shares.

The recorder's writer, the camera, the console's server, the sweep's and ``replicate --workers``' workers:
started with one thread per thread pool (:func:`start_process`), killed when their parent ends however it
ends (:func:`die_with_parent`), run below the real-time loop (:func:`lower_priority`).
"""

from __future__ import annotations

import os
import signal
from typing import Any

__all__ = ["lower_priority", "ONE_THREAD", "start_process", "die_with_parent", "exit_reason"]

#: the environment of a worker: one thread per thread pool (as Ray gives its tasks)
ONE_THREAD = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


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


def die_with_parent(parent: int) -> None:
    """Linux: be killed when the sweep's process ends (however it ends)."""
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:  # it ended before the line above
        os._exit(1)


def start_process(ctx: Any, target: Any, args: tuple, name: str) -> tuple[Any, Any]:
    """Start ``target(conn, *args)`` in a new process of ``ctx`` (``spawn``) with one thread per thread pool
    (:data:`ONE_THREAD`, as Ray gives its tasks); returns the process and the parent's end of its pipe. The
    sweep's local pool and ``replicate --workers`` (:mod:`myolearn.replicate.trial_pool`) start their workers so."""
    parent, child = ctx.Pipe()
    p = ctx.Process(target=target, args=(child, *args), name=name)
    unset = {k: v for k, v in ONE_THREAD.items() if k not in os.environ}
    os.environ.update(unset)  # the child's environment: one thread per worker
    try:
        p.start()
    finally:
        for k in unset:
            os.environ.pop(k, None)
    child.close()
    return p, parent


def exit_reason(code: int | None) -> str:
    if code is None:
        return "still running"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exited with status {code}"
