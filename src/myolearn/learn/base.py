"""What every learner shares: a JSON ``params()`` description, a state dict of
arrays, and turning kernel status codes into exceptions."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from . import _kernels as K
from ._memory import lazy_zeros

__all__ = ["Learner", "LEARNERS", "check_fraction", "check_positive", "weight_matrix"]

#: class name -> class, for rebuilding a learner from a checkpoint
LEARNERS: dict[str, type[Learner]] = {}


class Learner:
    """Base of the learners: ``params()``, ``get_state()``, ``set_state()``, ``from_params()``.

    The state is a flat ``dict[str, ndarray]`` (documented on each class) that
    holds everything that changes while learning: weights, traces, step
    counters and the random generator. ``params()`` holds everything fixed at
    construction, as JSON-serialisable values, so that
    ``type(l).from_params(l.params())`` followed by ``set_state(l.get_state())``
    gives a learner that continues bit-identically.
    """

    STATE_KEYS: ClassVar[tuple[str, ...]] = ()

    def __init_subclass__(cls, **kw: Any) -> None:
        super().__init_subclass__(**kw)
        LEARNERS[cls.__name__] = cls

    def params(self) -> dict[str, Any]:  # pragma: no cover - abstract
        raise NotImplementedError

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> Learner:
        return cls(**params)

    def get_state(self) -> dict[str, np.ndarray]:  # pragma: no cover - abstract
        raise NotImplementedError

    def set_state(self, state: Mapping[str, np.ndarray]) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    @staticmethod
    def _require(state: Mapping[str, np.ndarray], key: str, shape: tuple | None = None,
                 dtype: Any = np.float64, finite: bool = True) -> np.ndarray:
        """Fetch ``state[key]`` as ``dtype``, checking its shape and (for floats) finiteness."""
        if key not in state:
            raise ValueError(f"state has no {key!r} entry")
        a = np.asarray(state[key])
        if shape is not None and a.shape != tuple(shape):
            raise ValueError(f"state[{key!r}] has shape {a.shape}, expected {tuple(shape)}")
        a = a.astype(dtype, copy=False)
        if finite and np.issubdtype(a.dtype, np.floating) and not np.isfinite(a).all():
            raise ValueError(f"state[{key!r}] holds non-finite values")
        return a


def status_error(status: int, *, where: str = "") -> Exception:
    """The exception for a learning-kernel status code."""
    at = f" {where}" if where else ""
    if status == K.BAD_CUMULANT:
        return ValueError(f"cumulant is not finite{at}; nothing was learned from this step")
    if status == K.BAD_GAMMA:
        return ValueError(f"gamma must be in [0, 1]{at}; nothing was learned from this step")
    if status == K.BAD_REWARD:
        return ValueError(f"reward is not finite{at}; nothing was learned from this step")
    if status == K.DIVERGED:
        return FloatingPointError(
            f"the TD error or an actor gradient is not finite{at} (the learner diverged: "
            "reduce the step sizes); the weights were left as they were before this step")
    if status == K.BAD_INDEX:
        return IndexError(f"a feature index is outside [0, n_features){at}")
    return RuntimeError(f"learning kernel failed with status {status}{at}")


def check_fraction(name: str, v: float, *, low: float = 0.0, high: float = 1.0) -> float:
    v = float(v)
    if not (low <= v <= high):
        raise ValueError(f"{name} must be in [{low}, {high}], got {v}")
    return v


def check_positive(name: str, v: float, *, allow_zero: bool = False) -> float:
    v = float(v)
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise ValueError(f"{name} must be {'>= 0' if allow_zero else '> 0'} and finite, got {v}")
    return v


def weight_matrix(n_features: int, n_columns: int, prefault: bool = False) -> np.ndarray:
    """A zeroed float64 (n_features, n_columns) weight matrix.

    By default only the rows of features that were ever active become
    resident (lazily allocated 4 KiB pages, see :mod:`myolearn.learn._memory`).
    With ``prefault`` the whole matrix is written now, on huge pages: the
    fastest steps and no first-touch page fault later, at the cost of the
    full matrix in memory from the start.
    """
    return lazy_zeros((n_features, n_columns), np.float64, prefault)
