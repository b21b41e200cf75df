"""Loading learners from a checkpoint: rebuilt from their parameters, or into given learners once checked."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ...learn import LEARNERS, Learner
from ..compatibility import differences
from .format import DEFAULT_NAME, CheckpointError, _named
from .read import read_checkpoint


def _rebuild(path: Path, where: str, entry: Mapping[str, Any]) -> Learner:
    name = entry["class"]
    cls = LEARNERS.get(name)
    if cls is None:
        raise CheckpointError(path, f"{where}unknown learner class {name!r}")
    try:
        return cls.from_params(entry["params"])
    except (TypeError, ValueError, KeyError) as e:
        raise CheckpointError(path, f"{where}cannot rebuild {name} from its parameters ({e})") from e


def _restore(path: Path, where: str, learner: Learner, state: Mapping[str, np.ndarray]) -> None:
    try:
        learner.set_state(state)
    except (ValueError, KeyError, IndexError) as e:
        raise CheckpointError(path, f"{where}state does not fit the learner ({e})") from e


def _check_into(path: Path, where: str, entry: Mapping[str, Any], into: Learner) -> None:
    """``into`` must be of the checkpoint's class with equal ``params()``."""
    if type(into).__name__ != entry["class"]:
        raise CheckpointError(path, f"{where}holds a {entry['class']}, not a {type(into).__name__}")
    mine, theirs = json.loads(json.dumps(into.params())), entry["params"]
    if mine != theirs:
        diff = sorted(k for k in set(mine) | set(theirs) if mine.get(k) != theirs.get(k))
        try:
            phrases = differences(entry["class"], mine, entry["class"], theirs)
        except (KeyError, TypeError, ValueError):
            phrases = []
        more = f" ({'; '.join(phrases)})" if phrases else ""
        raise CheckpointError(path, f"{where}parameters differ from the learner's: {diff}{more}")


def _where(entries: Mapping[str, Any], name: str) -> str:
    return f"learner {name!r}: " if len(entries) > 1 or name != DEFAULT_NAME else ""


def _same_names(path: Path, entries: Mapping[str, Any], wanted: Mapping[str, Any], who: str) -> None:
    if set(entries) != set(wanted):
        raise CheckpointError(path, f"holds learners {sorted(entries)}, {who} {sorted(wanted)}")


def _load(
    path: Path, meta: dict[str, Any], states: dict[str, dict[str, np.ndarray]], into: Mapping[str, Learner] | None
) -> dict[str, Learner]:
    entries = meta["learners"]
    if into is None:
        out = {name: _rebuild(path, _where(entries, name), e) for name, e in entries.items()}
        for name, learner in out.items():
            _restore(path, _where(entries, name), learner, states[name])
        return out
    _same_names(path, entries, into, "expected")
    for name, learner in into.items():
        _check_into(path, _where(entries, name), entries[name], learner)
    done: list[tuple[Learner, dict[str, np.ndarray]]] = []
    try:
        for name, learner in into.items():
            before = learner.get_state() if len(into) > 1 else None
            _restore(path, _where(entries, name), learner, states[name])
            done.append((learner, before))
    except Exception:
        for learner, before in done:  # all or nothing: put back the learners already restored
            learner.set_state(before)
        raise
    return dict(into)


def load_learners(path: os.PathLike | str, into: Mapping[str, Learner] | None = None) -> dict[str, Learner]:
    """Load every learner of a checkpoint (either version): name -> learner, each continuing exactly.

    ``into``: existing learners to restore instead of rebuilding them, by
    name; the names must be the file's, and each learner's class and
    ``params()`` must equal the saved ones (otherwise :class:`CheckpointError`
    names the learner and the differing parameters). All or nothing: on any
    error every learner is left as it was.
    """
    path = Path(path)
    if into is not None:
        if not isinstance(into, Mapping):
            raise TypeError(
                f"into must be a mapping name -> Learner (for one learner: load_checkpoint), got {type(into).__name__}"
            )
        into = _named(into)
    meta, states = read_checkpoint(path)
    return _load(path, meta, states, into)


def _only(path: Path, meta: dict[str, Any]) -> str:
    names = sorted(meta["learners"])
    if len(names) != 1:
        raise CheckpointError(path, f"holds {len(names)} learners ({', '.join(names)}): load them with load_learners")
    return names[0]


def load_checkpoint(path: os.PathLike | str, into: Learner | None = None) -> Learner:
    """Load a checkpoint holding one learner (either version), which continues exactly where it stopped.

    ``into``: an existing learner to restore instead of rebuilding one; its
    class and ``params()`` must equal the checkpoint's (otherwise
    CheckpointError names the differing parameters); it is left unchanged
    on any error.
    """
    path = Path(path)
    if into is not None and not isinstance(into, Learner):
        raise TypeError(f"into must be a Learner, got {type(into).__name__}")
    meta, states = read_checkpoint(path)
    name = _only(path, meta)
    return _load(path, meta, states, None if into is None else {name: into})[name]


def load_compatible(path: os.PathLike | str, expected: Learner | Mapping[str, Learner]) -> Learner | dict[str, Learner]:
    """Load a checkpoint's learners if they fit where ``expected`` was built (the live runtime's check).

    Parameters
    ----------
    path : the checkpoint file.
    expected : the learner a preset builds (the file must hold one learner),
        or its learners by name (the file must hold the same names).

    Returns
    -------
    Learner or dict
        The checkpoint's learners rebuilt with their own parameters (step
        sizes may differ from ``expected``'s) and restored: one learner, or a
        dict by name.

    Raises
    ------
    CheckpointError
        Naming the file and every structural difference
        (:func:`compatibility`), learner by learner, before anything is rebuilt.
    """
    path = Path(path)
    single = isinstance(expected, Learner)
    meta, states = read_checkpoint(path)
    entries = meta["learners"]
    if single:
        want = {_only(path, meta): expected}
    else:
        want = _named(expected)
        _same_names(path, entries, want, "the controller expects")
    problems = []
    for name, learner in want.items():
        e = entries[name]
        try:
            found = differences(
                type(learner).__name__, json.loads(json.dumps(learner.params())), e["class"], e["params"]
            )
        except (KeyError, TypeError, ValueError) as err:
            raise CheckpointError(
                path, f"{_where(entries, name)}parameters of {e['class']} are malformed ({type(err).__name__}: {err})"
            ) from err
        problems += [f"{_where(entries, name)}{p}" for p in found]
    if problems:
        raise CheckpointError(path, "does not fit: " + "; ".join(problems))
    out = _load(path, meta, states, None)
    return out[next(iter(want))] if single else out
