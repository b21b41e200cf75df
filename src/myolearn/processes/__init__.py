"""The helper-process kit: what every process myolearn starts beside its own shares.

The recorder's writer (:mod:`myolearn.io.rosbag.writer`), the camera (:mod:`myolearn.io.camera`), the
console's server (:mod:`myolearn.web.server`), the checkpoint writer (:mod:`myolearn.runtime.saver`), the
sweep's and ``replicate --workers``' workers (:mod:`myolearn.sweep.pool`, :mod:`myolearn.replicate.trial_pool`):

- started (:mod:`.spawn`): :func:`spawn` runs ``module.function(spec)`` in a new interpreter, in a session of
  its own (a Ctrl-C to the terminal does not reach it), with the child's environment and a name;
  :func:`start_process` starts a ``multiprocessing`` worker with one thread per thread pool (:data:`ONE_THREAD`);
- in the child (:mod:`.child`): :func:`lower_priority` (SCHED_IDLE or a nice increment), :func:`run_on`
  (``sched_setaffinity`` to the given CPUs), :func:`die_with_parent` (``PR_SET_PDEATHSIG`` and the ``getppid``
  race check), :func:`set_name`;
- talking (:mod:`.framing`): length-prefixed tagged frames over a pipe or socket, with a size limit and a
  :class:`FrameError` naming the stream for a truncated or oversize frame;
- sharing memory (:mod:`.ring`): :class:`Ring`, one single-producer single-consumer ring of records in
  shared memory (the recorder's hand-off to its writer, the console's messages and commands).

It imports only the standard library and numpy: every floor of the package may import it.
"""

from __future__ import annotations

from .child import die_with_parent, lower_priority, run_on, set_name
from .framing import MAX_FRAME, FrameError, Frames, frame, send_frame
from .ring import Ring, map_shared, shared_file, shm_path
from .spawn import HEAP_ENV, ONE_THREAD, exit_reason, spawn, start_process

__all__ = [
    "spawn",
    "start_process",
    "exit_reason",
    "ONE_THREAD",
    "HEAP_ENV",
    "lower_priority",
    "run_on",
    "die_with_parent",
    "set_name",
    "frame",
    "send_frame",
    "Frames",
    "FrameError",
    "MAX_FRAME",
    "Ring",
    "shm_path",
    "shared_file",
    "map_shared",
]
