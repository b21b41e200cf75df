"""The checkpoint file's format: its name and versions, the error naming a file, the arrays' digests."""

from __future__ import annotations

import hashlib
import os
import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ...learn import Learner

FORMAT = "myolearn-checkpoint"
VERSION = 2
SUPPORTED_VERSIONS = (1, 2)
#: the name of a learner saved on its own (and of the learner of a version-1 file)
DEFAULT_NAME = "learner"
_META = "__meta__"
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.\-]*")


class CheckpointError(ValueError):
    """A checkpoint file that cannot be used: names the file and the problem."""

    def __init__(self, path: os.PathLike | str, problem: str) -> None:
        self.path = Path(path)
        self.problem = problem
        super().__init__(f"checkpoint {self.path}: {problem}")


def _digest(a: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()


def _check_digest(path: Path, entry: str, a: np.ndarray, expected: str) -> None:
    """The SHA-256 check of one array (a separate function so that a test can show what it alone catches)."""
    if _digest(a) != expected:
        raise CheckpointError(path, f"array {entry!r} does not match its checksum (corrupted or altered)")


def _named(learners: Learner | Mapping[str, Learner]) -> dict[str, Learner]:
    """``learners`` as a name -> Learner dict, checked."""
    if isinstance(learners, Learner):
        return {DEFAULT_NAME: learners}
    if not isinstance(learners, Mapping):
        raise TypeError(f"learners must be a Learner or a mapping name -> Learner, got {type(learners).__name__}")
    if not learners:
        raise ValueError("learners is empty: nothing to save")
    out = {}
    for name, learner in learners.items():
        if not isinstance(name, str) or not _NAME.fullmatch(name):
            raise ValueError(
                f"learner name {name!r} must be letters, digits, '_', '.' or '-' (not starting with '.' or '-')"
            )
        if not isinstance(learner, Learner):
            raise TypeError(f"learners[{name!r}] is a {type(learner).__name__}, not a Learner")
        out[name] = learner
    return out
