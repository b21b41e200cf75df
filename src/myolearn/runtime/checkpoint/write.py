"""Writing a checkpoint: the learners' states and the metadata, atomically (temporary file, fsync, rename)."""

from __future__ import annotations

import json
import os
import secrets
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ... import __version__
from ...learn import Learner
from .format import _META, _NAME, FORMAT, VERSION, _digest, _named


def save_checkpoint(
    path: os.PathLike | str, learners: Learner | Mapping[str, Learner], extra: Mapping[str, Any] | None = None
) -> Path:
    """Write the learners' states to ``path`` atomically; returns the path.

    Parameters
    ----------
    path : file to write (conventionally ``*.npz``); its folder must exist.
    learners : one :class:`~myolearn.learn.Learner` (saved as ``"learner"``),
        or a mapping name -> Learner (names: letters, digits, ``_ . -``), for
        example ``{"horde": horde, "ac": ac}`` for a 2013 controller.
    extra : JSON-serialisable metadata stored beside the states.

    Everything is gathered and serialised before the file is opened; a
    failure while writing (``OSError``, with a note naming the file) removes
    the temporary file and leaves any previous checkpoint at ``path`` as it was.
    """
    named = _named(learners)
    return save_states(path, {name: (type(l).__name__, l.params(), l.get_state()) for name, l in named.items()}, extra)


def save_states(
    path: os.PathLike | str,
    states: Mapping[str, tuple[str, Mapping[str, Any], Mapping[str, np.ndarray]]],
    extra: Mapping[str, Any] | None = None,
) -> Path:
    """Write learners' states given as name -> (class name, ``params()``, ``get_state()``): the file
    :func:`save_checkpoint` writes (it calls this), for a writer that holds copies of the states and not the
    learners (:mod:`myolearn.runtime.saver`)."""
    path = Path(path)
    arrays: dict[str, np.ndarray] = {}
    entries: dict[str, Any] = {}
    for name, (cls, params, state) in states.items():
        if not isinstance(name, str) or not _NAME.fullmatch(name):
            raise ValueError(f"learner name {name!r} must be letters, digits, '_', '.' or '-'")
        info = {}
        for key, value in state.items():
            if not isinstance(key, str) or not _NAME.fullmatch(key):
                raise ValueError(f"learner {name!r}: state key {key!r} is not a plain name")
            a = np.ascontiguousarray(value)
            if a.dtype.hasobject:
                raise TypeError(f"learner {name!r}: state[{key!r}] holds Python objects (checkpoints hold no pickle)")
            arrays[f"{name}/{key}"] = a
            info[key] = {"dtype": str(a.dtype), "shape": list(a.shape), "sha256": _digest(a)}
        entries[name] = {"class": cls, "params": dict(params), "arrays": info}
    if extra is not None and not isinstance(extra, Mapping):
        raise TypeError(f"extra must be a mapping, got {type(extra).__name__}")
    meta = {
        "format": FORMAT,
        "version": VERSION,
        "myolearn": __version__,
        "learners": entries,
        "extra": dict(extra or {}),
    }
    try:
        meta_json = json.dumps(meta, sort_keys=True)
    except (TypeError, ValueError) as e:
        raise TypeError(f"checkpoint metadata (extra or params) is not JSON-serialisable: {e}") from e
    meta_bytes = np.frombuffer(meta_json.encode("utf-8"), dtype=np.uint8)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}")
    try:
        with open(tmp, "xb") as f:
            np.savez(f, **{_META: meta_bytes}, **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as e:
        tmp.unlink(missing_ok=True)
        if isinstance(e, OSError):
            e.add_note(f"while writing checkpoint {path} (the previous file, if any, is unchanged)")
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
