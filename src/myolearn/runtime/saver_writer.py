"""The checkpoint writer: a process of its own, started before a session's clock (:mod:`myolearn.runtime.saver`).

:func:`main` (or ``python -m myolearn.runtime.saver_writer SPEC``; SPEC: JSON with the session's ``pid``, the
address and size of a ``probe`` array of the session's, ``bytes``: the learners' weights in bytes, ``fd``: a shared
memory buffer's descriptor, ``cpus``: where to run, or None; it runs at nice 10). It waits for ``go`` on
stdin (the session has let it read its memory; ``no``: the session copies), then answers one line:
``{"direct": true}`` when it can read the session's memory itself (``process_vm_readv``, Linux: the same
user, and a Yama ptracer grant, which the session gives), having faulted in a buffer for the weights; else
``{"direct": false, "why": ...}`` and the session copies the weights into the shared buffer in slices.
Then, for each job line (the learners' arrays, each at an ``addr`` in the session's memory or an
``offset`` in the shared buffer): ``{"copied": true}`` once every array is read (direct mode: the session
gives learning back), then ``{"ok": true, "path": ...}`` or ``{"ok": false, "error": ...}`` once the file
is written (:func:`~myolearn.runtime.checkpoint.save_states`: the touched weight rows, digests, an atomic
rename).
"""

from __future__ import annotations

import ctypes
import json
import mmap
import os
import sys
from typing import Any

import numpy as np

from ..processes import lower_priority, run_on

__all__ = ["read_process", "serve", "main"]


class _IOVec(ctypes.Structure):
    _fields_ = [("iov_base", ctypes.c_void_p), ("iov_len", ctypes.c_size_t)]


_libc = ctypes.CDLL(None, use_errno=True)
_CHUNK = 1 << 26  # bytes per call (64 MiB)


def read_process(pid: int, addr: int, out: np.ndarray) -> None:
    """Read ``out.nbytes`` bytes at ``addr`` in process ``pid`` into ``out`` (C-contiguous); OSError if refused."""
    view = out.reshape(-1).view(np.uint8)
    done, n = 0, view.size
    while done < n:
        k = min(_CHUNK, n - done)
        local = _IOVec(view.ctypes.data + done, k)
        remote = _IOVec(addr + done, k)
        got = _libc.process_vm_readv(pid, ctypes.byref(local), 1, ctypes.byref(remote), 1, 0)
        if got <= 0:
            err = ctypes.get_errno()
            raise OSError(err, f"process_vm_readv of process {pid}: {os.strerror(err) if err else 'nothing read'}")
        done += got


def _answer(out, **kw: Any) -> None:
    out.write((json.dumps(kw) + "\n").encode())
    out.flush()


def _arrays(job: dict[str, Any], pid: int, weights: np.ndarray | None, fd: int):
    """The job's arrays: read from the session (``addr``) or viewed in the shared buffer (``offset``)."""
    buf = None
    if any("offset" in (e["weights"] or {}) for e in job["learners"].values()):
        size = os.fstat(fd).st_size
        buf = np.frombuffer(mmap.mmap(fd, size, flags=mmap.MAP_SHARED, prot=mmap.PROT_READ), dtype=np.uint8)
    used = 0

    def get(spec: dict[str, Any], big: bool) -> np.ndarray:
        nonlocal used
        dtype, shape = np.dtype(spec["dtype"]), tuple(spec["shape"])
        n = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
        if "offset" in spec:
            return buf[spec["offset"] : spec["offset"] + n].view(dtype).reshape(shape)
        if big and weights is not None and used + n <= weights.size:
            a = weights[used : used + n].view(dtype).reshape(shape)
            used += n
        else:
            a = np.empty(shape, dtype)
        read_process(pid, spec["addr"], a)
        return a

    out = {}
    for name, e in job["learners"].items():
        W = get(e["weights"], True) if e["weights"] is not None else None
        small = {key: (None if a is None else get(a, False)) for key, a in e["arrays"].items()}
        out[name] = (e["class"], e["params"], W, small)
    return out


def serve(spec: dict[str, Any]) -> int:
    """The writer's life: the probe, then one job after another until stdin closes (the module docstring)."""
    out = sys.stdout.buffer
    pid, fd = int(spec["pid"]), int(spec["fd"])
    lower_priority(10)  # never in the loop's way: a lower priority, another CPU than the loop's
    try:
        run_on(spec.get("cpus") or None)
    except (OSError, AttributeError):  # pragma: no cover - not Linux, or CPUs taken away
        pass
    go = sys.stdin.buffer.readline().strip() == b"go"  # the session has granted the read (or copies itself)
    weights = None
    try:
        if not go:
            raise OSError(0, "the session copies the weights itself")
        probe = np.zeros(8, dtype=np.uint64)
        read_process(pid, int(spec["probe"]), probe)
        if probe.tolist() != list(range(1, 9)):
            raise OSError(0, "the probe read back other values")
        weights = np.ones(int(spec["bytes"]), dtype=np.uint8)  # every page present before the first save
        _answer(out, direct=True)
    except OSError as e:
        _answer(out, direct=False, why=str(e))
    from ..learn.base import touched_rows  # (after the answer: the session waits for it before its clock)
    from .checkpoint import save_states

    for line in sys.stdin.buffer:
        job = json.loads(line)
        try:
            got = _arrays(job, pid, weights, fd)
            _answer(out, copied=True)
            states = {}
            for name, (cls, params, W, small) in got.items():
                state = {}
                for key, a in small.items():
                    if a is None and key == "W_rows":
                        rows = touched_rows(W)
                        state["W_rows"], state["W_vals"] = rows, W[rows]
                    elif a is not None:
                        state[key] = a
                states[name] = (cls, params, state)
            path = save_states(job["path"], states, {**job["extra"], "t": job["t"]})
            _answer(out, ok=True, path=str(path))
        except Exception as e:  # noqa: BLE001 - every failure is an answer; the session says it
            _answer(out, copied=True, ok=False, error=f"{type(e).__name__}: {e}")
    return 0


def main(spec: str) -> None:
    """The writer process's entry point (:func:`myolearn.processes.spawn`): ``spec`` as JSON."""
    sys.exit(serve(json.loads(spec)))


if __name__ == "__main__":
    main(sys.argv[1])
