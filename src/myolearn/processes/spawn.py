"""Starting a helper process: a new interpreter (:func:`spawn`) or a ``multiprocessing`` worker."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

__all__ = ["spawn", "start_process", "exit_reason", "ONE_THREAD", "HEAP_ENV"]

#: the environment of a worker: one thread per thread pool (OpenMP, OpenBLAS, MKL), as Ray sets for a task of one
#: CPU (two workers each running BLAS on both of two cores slow each other down); a variable already set is kept
ONE_THREAD = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

HEAP_ENV = {"MALLOC_MMAP_THRESHOLD_": str(16 << 20), "MALLOC_TRIM_THRESHOLD_": str(64 << 20)}
"""glibc's malloc settings for a process that handles frame-sized buffers (the recorder's writer, the camera).

By default glibc maps every allocation of over 128 KiB afresh and returns it to the kernel when freed, so
each frame's buffers are new pages: about 17,000 page faults a second at 30 frames of 640 x 480 (measured),
each a zeroed page and, on a virtual machine, often a page the host must back again. Served from the heap
and kept there (allocations up to 16 MiB, up to 64 MiB of free heap kept), the same pages are reused:
about 100 faults a second (the recorder's writer: from about 11 % of a core to 6-8 %). Other C libraries
ignore these variables. :func:`spawn` sets them (``heap=True``) unless the environment already does.
"""


def spawn(
    target: str,
    *args: str,
    name: str | None = None,
    env: Mapping[str, str] | None = None,
    drop_env: Iterable[str] = (),
    heap: bool = False,
    pass_fds: Sequence[int] = (),
    stdin: Any = subprocess.DEVNULL,
    stdout: Any = None,
    new_session: bool = True,
) -> subprocess.Popen:
    """Run ``function(*args)`` of ``target`` (``"package.module:function"``) in a new Python interpreter.

    The child's command line is ``python -c CODE ARG...`` (its arguments from ``sys.argv[3]`` on).
    ``name``: the child's process name (``PR_SET_NAME``, 15 bytes at most, what ``ps`` and ``top``
    show), set before the target is imported. Its environment: this process's (or ``env``) without the
    variables ``drop_env`` names (a secret it must not inherit), plus :data:`HEAP_ENV` with ``heap``
    (where not set). ``new_session``: a session of its own (a Ctrl-C to the terminal does not reach it;
    the parent decides when it stops). ``pass_fds``: descriptors it inherits (the ends of its pipes).
    """
    module, sep, function = target.partition(":")
    if not sep or not module or not function.isidentifier():
        raise ValueError(f"spawn target must be 'package.module:function', got {target!r}")
    child = dict(os.environ if env is None else env)
    for key in drop_env:
        child.pop(key, None)
    if heap:
        for key, value in HEAP_ENV.items():
            child.setdefault(key, value)
    code = f"import sys; from {module} import {function}; {function}(*sys.argv[1:])"
    if name is not None:
        code = f"from myolearn.processes.child import set_name; set_name({name!r}); " + code
    return subprocess.Popen(
        [sys.executable, "-c", code, *args],
        pass_fds=tuple(pass_fds),
        stdin=stdin,
        stdout=stdout,
        start_new_session=new_session,
        env=child,
    )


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
    """A process's exit code as words: ``"exited with status 1"``, ``"killed by SIGKILL"``, ``"still running"``."""
    if code is None:
        return "still running"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exited with status {code}"
