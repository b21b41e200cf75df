"""Checkpoints: a learner's state dict saved without pickle, written atomically.

File format (version 1): a NumPy ``.npz`` archive (a zip of ``.npy``
arrays, read back with ``allow_pickle=False``) holding every state array
under its own name, plus ``__meta__``: UTF-8 JSON bytes (a uint8 array) with

* ``format``: ``"myolearn-checkpoint"``, ``version``: 1;
* ``learner``: the class name, ``params``: its ``params()`` (so the learner
  can be rebuilt), ``myolearn``: the package version;
* ``arrays``: for each array its dtype, shape and SHA-256 of its bytes;
* ``extra``: anything the caller adds (for example the run's configuration).

Writing goes to a temporary file in the same folder, is flushed and
fsync'ed, then renamed over the target (and the folder fsync'ed), so a crash
leaves either the old checkpoint or the new one, never a mixture. Reading
checks the zip's CRCs, the hashes, the shapes and the parameters, and raises
:class:`CheckpointError` naming the file and what is wrong.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..learn import LEARNERS, Learner

__all__ = ["CheckpointError", "save_checkpoint", "load_checkpoint", "read_checkpoint", "FORMAT", "VERSION"]

FORMAT = "myolearn-checkpoint"
VERSION = 1
_META = "__meta__"


class CheckpointError(ValueError):
    """A checkpoint file that cannot be used: names the file and the problem."""

    def __init__(self, path: os.PathLike | str, problem: str) -> None:
        self.path = Path(path)
        self.problem = problem
        super().__init__(f"checkpoint {self.path}: {problem}")


def _digest(a: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()


def save_checkpoint(path: os.PathLike | str, learner: Learner, extra: Mapping[str, Any] | None = None) -> Path:
    """Write ``learner``'s state to ``path`` atomically; returns the path.

    Parameters
    ----------
    path : file to write (conventionally ``*.npz``); its folder must exist.
    learner : any :class:`~myolearn.learn.Learner`.
    extra : JSON-serialisable metadata stored beside the state.
    """
    path = Path(path)
    state = learner.get_state()
    if _META in state:
        raise ValueError(f"state key {_META!r} is reserved")
    meta = {
        "format": FORMAT,
        "version": VERSION,
        "learner": type(learner).__name__,
        "params": learner.params(),
        "myolearn": __version__,
        "arrays": {k: {"dtype": str(v.dtype), "shape": list(v.shape), "sha256": _digest(v)} for k, v in state.items()},
        "extra": dict(extra or {}),
    }
    meta_bytes = np.frombuffer(json.dumps(meta, sort_keys=True).encode("utf-8"), dtype=np.uint8)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            np.savez(f, **{_META: meta_bytes}, **state)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    try:  # make the rename itself durable
        fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError:  # pragma: no cover - some filesystems refuse fsync on folders
        pass
    return path


def read_checkpoint(path: os.PathLike | str) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Read and verify a checkpoint: returns ``(meta, state)`` or raises CheckpointError."""
    path = Path(path)
    if not path.exists():
        raise CheckpointError(path, "no such file")
    try:
        raw = path.read_bytes()
        with np.load(io.BytesIO(raw), allow_pickle=False) as z:
            if _META not in z.files:
                raise CheckpointError(path, "not a myolearn checkpoint (no __meta__ entry)")
            arrays = {k: z[k] for k in z.files}
    except CheckpointError:
        raise
    except (zipfile.BadZipFile, EOFError) as e:
        raise CheckpointError(path, f"truncated or corrupted archive ({e})") from e
    except ValueError as e:  # np.load on something that is not an npz, or pickled content
        raise CheckpointError(path, f"unreadable ({e})") from e
    try:
        meta = json.loads(arrays.pop(_META).tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise CheckpointError(path, f"metadata is not valid JSON ({e})") from e
    if meta.get("format") != FORMAT:
        raise CheckpointError(path, f"format is {meta.get('format')!r}, expected {FORMAT!r}")
    if meta.get("version") != VERSION:
        raise CheckpointError(path, f"format version {meta.get('version')!r} is not supported (this is {VERSION})")
    listed = meta.get("arrays", {})
    if set(listed) != set(arrays):
        missing = sorted(set(listed) - set(arrays))
        unexpected = sorted(set(arrays) - set(listed))
        raise CheckpointError(path, f"arrays do not match the metadata (missing {missing}, unexpected {unexpected})")
    for k, a in arrays.items():
        info = listed[k]
        if str(a.dtype) != info["dtype"] or list(a.shape) != info["shape"]:
            raise CheckpointError(path, f"array {k!r} is {a.dtype}{list(a.shape)}, metadata says "
                                        f"{info['dtype']}{info['shape']}")
        if _digest(a) != info["sha256"]:
            raise CheckpointError(path, f"array {k!r} does not match its checksum (corrupted)")
    return meta, arrays


def load_checkpoint(path: os.PathLike | str, into: Learner | None = None) -> Learner:
    """Load a checkpoint, rebuilding the learner it holds or restoring ``into``.

    Parameters
    ----------
    path : the checkpoint file.
    into : an existing learner to restore; its class and ``params()`` must
        equal the checkpoint's (otherwise CheckpointError names the
        differing parameters) and it is left unchanged on any error.

    Returns
    -------
    The learner, which continues exactly where the saved one stopped.
    """
    meta, state = read_checkpoint(path)
    name = meta.get("learner")
    if into is None:
        cls = LEARNERS.get(name)
        if cls is None:
            raise CheckpointError(path, f"unknown learner class {name!r}")
        try:
            into = cls.from_params(meta["params"])
        except (TypeError, ValueError) as e:
            raise CheckpointError(path, f"cannot rebuild {name} from its parameters ({e})") from e
    else:
        if type(into).__name__ != name:
            raise CheckpointError(path, f"holds a {name}, not a {type(into).__name__}")
        mine = json.loads(json.dumps(into.params()))
        if mine != meta["params"]:
            diff = sorted(k for k in set(mine) | set(meta["params"]) if mine.get(k) != meta["params"].get(k))
            raise CheckpointError(path, f"parameters differ from the learner's: {diff}")
    try:
        into.set_state(state)
    except (ValueError, KeyError) as e:
        raise CheckpointError(path, f"state does not fit the learner ({e})") from e
    return into
