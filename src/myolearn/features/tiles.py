"""Grid tile coding: several resolutions, offset tilings, optional hashing, a bias unit.

A :class:`TileCoder` maps an observation (a vector of ``d`` real or integer
inputs) to the indices of its active binary features. Each :class:`Tiling`
group lays ``n_tilings`` grids of ``resolution ** len(inputs)`` tiles over a
subset of the inputs (as RLPark's ``addTileCoder(inputIndexes, resolution,
nbTilings)``); the groups' features are concatenated, and one always-active
bias unit may be added. Exactly one tile per tiling is active, so the number
of active features ``m`` is the total number of tilings plus the bias.

Continuous inputs are first normalised to [0, 1] with the ranges given to
the coder; values outside are clipped to the range and counted per input in
:attr:`TileCoder.clip_counts`. NaN or infinite inputs raise ``ValueError``
naming the input. Integer inputs (for example an object class) pick a tile
directly by their value, with no offsets and no generalisation between
values.

Offsets (a reading of the papers' "incrementally offset tilings"): tiling
``t`` of a group of ``T`` is shifted along its ``k``-th axis by
``frac(t * (2k + 1) / T)`` tile widths ("asymmetric", the displacement
vector (1, 3, 5, ...) recommended by Sutton and Barto 2018, sec. 9.5.4), or by
``t / T`` on every axis ("uniform"). Every tiling keeps exactly
``N ** d`` tiles: the first tile of a shifted grid is narrower and the last
one wider, which is what makes the 2011 paper's count of 4,636,426 features
come out exactly.

Hashing (the Vasan and Pilarski configuration): with ``memory_size`` set,
each (tiling, tile) pair is hashed into ``[0, memory_size)`` by a fixed 64-bit
integer mix (SplitMix64), identical in every process and platform. Two
tilings can collide on one index; the feature vector is then the count of
tilings on that index (the learners' dot products and traces treat the
index list as that count vector), and ``m`` still counts tilings.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from . import _kernels

__all__ = ["Tiling", "TileCoder"]


@dataclass(frozen=True)
class Tiling:
    """A group of ``n_tilings`` offset grid tilings at one ``resolution``.

    Parameters
    ----------
    inputs : tuple of int
        Which observation components this group tiles (in order).
    resolution : int
        Tiles per continuous axis (``N``); integer inputs use their number of
        values instead.
    n_tilings : int
        Number of offset copies of the grid.
    """

    inputs: tuple[int, ...]
    resolution: int
    n_tilings: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "inputs", tuple(int(i) for i in self.inputs))
        if not self.inputs:
            raise ValueError("Tiling.inputs must name at least one input")
        if len(set(self.inputs)) != len(self.inputs):
            raise ValueError(f"Tiling.inputs has a repeated input: {self.inputs}")
        if int(self.resolution) < 1:
            raise ValueError(f"Tiling.resolution must be >= 1, got {self.resolution}")
        if int(self.n_tilings) < 1:
            raise ValueError(f"Tiling.n_tilings must be >= 1, got {self.n_tilings}")


class TileCoder:
    """Map observations to active feature indices by multi-resolution tile coding.

    Parameters
    ----------
    ranges : sequence of (low, high)
        Range of each input, used to normalise continuous inputs to [0, 1]
        (ignored for integer inputs). ``len(ranges)`` is the number of inputs.
    tilings : sequence of Tiling
        The tiling groups, concatenated in this order.
    integer_inputs : mapping {input: n_values}, optional
        Inputs that take integer values ``0 .. n_values - 1``.
    memory_size : int, optional
        Hash all tilings into this many features (plus the bias unit).
    bias : bool
        Add one always-active feature (the last index).
    offsets : {"asymmetric", "uniform"}
        How tilings within a group are displaced (see the module docstring).
    hash_seed : int
        Seed of the hash (only with ``memory_size``).

    Attributes
    ----------
    n_features : int
        Length of the binary feature vector.
    n_active : int
        Number of active features per observation (``m``).
    clip_counts : ndarray of int64, shape (n_inputs,)
        How many times each input was clipped into its range.
    dense_layout : bool
        Every tiling covers all inputs in order and none is an integer input: the compiled coder then
        takes its unrolled path (the same indices, faster).

    Examples
    --------
    The 2011 paper's configuration:

    >>> tc = TileCoder([(0, 1)] * 4,
    ...                [Tiling((0, 1, 2, 3), n, 25) for n in (5, 8, 12, 20)])
    >>> tc.n_features, tc.n_active
    (4636426, 101)
    """

    def __init__(
        self,
        ranges: Sequence[tuple[float, float]],
        tilings: Sequence[Tiling],
        *,
        integer_inputs: Mapping[int, int] | None = None,
        memory_size: int | None = None,
        bias: bool = True,
        offsets: str = "asymmetric",
        hash_seed: int = 0,
    ) -> None:
        rng = np.asarray(ranges, dtype=np.float64)
        if rng.ndim != 2 or rng.shape[1] != 2 or rng.shape[0] < 1:
            raise ValueError(f"ranges must be a sequence of (low, high) pairs, got shape {rng.shape}")
        d = rng.shape[0]
        integer_inputs = {int(k): int(v) for k, v in (integer_inputs or {}).items()}
        for j, k in integer_inputs.items():
            if not 0 <= j < d:
                raise ValueError(f"integer input {j} is not one of the {d} inputs")
            if k < 1:
                raise ValueError(f"integer input {j} must take at least 1 value, got {k}")
        for j in range(d):
            if j in integer_inputs:
                continue
            lo, hi = rng[j]
            if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
                raise ValueError(f"range of input {j} must be finite with high > low, got ({lo}, {hi})")
        if offsets not in ("asymmetric", "uniform"):
            raise ValueError(f"offsets must be 'asymmetric' or 'uniform', got {offsets!r}")
        tilings = [t if isinstance(t, Tiling) else Tiling(*t) for t in tilings]
        if not tilings:
            raise ValueError("at least one Tiling is needed")
        for g in tilings:
            for j in g.inputs:
                if not 0 <= j < d:
                    raise ValueError(f"Tiling {g} names input {j}, but there are {d} inputs")
        if memory_size is not None and int(memory_size) < 1:
            raise ValueError(f"memory_size must be >= 1, got {memory_size}")

        self.ranges = [tuple(map(float, r)) for r in rng]
        self.tilings = tuple(tilings)
        self.integer_inputs = integer_inputs
        self.memory_size = None if memory_size is None else int(memory_size)
        self.bias = bool(bias)
        self.offsets = offsets
        self.hash_seed = int(hash_seed)
        self.n_inputs = d

        n_values = np.zeros(d, dtype=np.int64)
        for j, k in integer_inputs.items():
            n_values[j] = k
        span = rng[:, 1] - rng[:, 0]
        inv_span = np.where(n_values > 0, 0.0, 1.0 / np.where(span == 0, 1.0, span))

        T = sum(g.n_tilings for g in tilings)
        dmax = max(len(g.inputs) for g in tilings)
        t_inputs = np.zeros((T, dmax), dtype=np.int64)
        t_shift = np.zeros((T, dmax), dtype=np.float64)
        t_stride = np.zeros((T, dmax), dtype=np.int64)
        t_ndim = np.zeros(T, dtype=np.int64)
        t_res = np.zeros(T, dtype=np.int64)
        t_base = np.zeros(T, dtype=np.int64)
        base = 0
        row = 0
        for g in tilings:
            sizes = [int(n_values[j]) if n_values[j] > 0 else int(g.resolution) for j in g.inputs]
            per_tiling = int(np.prod(sizes, dtype=object))
            strides = np.cumprod([1] + sizes[:-1])
            for t in range(g.n_tilings):
                t_ndim[row] = len(g.inputs)
                t_res[row] = g.resolution
                t_base[row] = base
                for a, j in enumerate(g.inputs):
                    t_inputs[row, a] = j
                    t_stride[row, a] = strides[a]
                    if n_values[j] == 0:
                        if offsets == "uniform":
                            t_shift[row, a] = t / g.n_tilings
                        else:
                            t_shift[row, a] = ((t * (2 * a + 1)) % g.n_tilings) / g.n_tilings
                base += per_tiling
                row += 1
        self.n_tilings = T
        self._n_unhashed = base
        n_tiles = self.memory_size if self.memory_size is not None else base
        self.n_features = n_tiles + (1 if self.bias else 0)
        self.n_active = T + (1 if self.bias else 0)
        self.bias_index = n_tiles if self.bias else -1
        self.clip_counts = np.zeros(d, dtype=np.int64)
        self._u = np.zeros(d, dtype=np.float64)
        # every tiling over all inputs in order, none an integer: the kernel's unrolled path (see _kernels.tile_code)
        dense = not integer_inputs and all(g.inputs == tuple(range(d)) for g in tilings)
        self.dense_layout = dense
        axes = (np.int64(0),) * d if dense else ()
        # the argument tuple shared with every compiled caller
        self.kernel_args = (
            rng[:, 0].copy(),
            inv_span,
            n_values,
            t_inputs,
            t_ndim,
            t_res,
            t_shift,
            t_stride,
            t_base,
            np.int64(self.memory_size or 0),
            np.int64(self.bias_index),
            np.int64(self.hash_seed),
            self._u,
            self.clip_counts,
            axes,
        )

    # ------------------------------------------------------------------ API
    def indices(self, obs: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Active feature indices of one observation.

        Parameters
        ----------
        obs : array_like, shape (n_inputs,)
        out : ndarray of int64, shape (n_active,), optional
            Written in place and returned (avoids an allocation per step).

        Returns
        -------
        ndarray of int64, shape (n_active,)
        """
        x = self._as_obs(obs)
        if out is None:
            out = np.empty(self.n_active, dtype=np.int64)
        status = _kernels.tile_code(x, *self.kernel_args, out)
        if status:
            raise self.error(status, x)
        return out

    __call__ = indices

    def indices_batch(self, X: np.ndarray) -> np.ndarray:
        """Active indices of every row of ``X`` (shape (T, n_inputs)) as (T, n_active)."""
        X = np.ascontiguousarray(X, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != self.n_inputs:
            raise ValueError(f"X must have shape (T, {self.n_inputs}), got {X.shape}")
        out = np.empty((X.shape[0], self.n_active), dtype=np.int64)
        row, status = _kernels.tile_code_batch(X, *self.kernel_args, out)
        if status:
            raise self.error(status, X[row], row=row)
        return out

    def dense(self, obs: np.ndarray) -> np.ndarray:
        """The feature vector itself (float64, length n_features): for tests and small coders."""
        x = np.zeros(self.n_features)
        np.add.at(x, self.indices(obs), 1.0)
        return x

    def error(self, status: int, obs: np.ndarray, row: int | None = None) -> ValueError:
        """The ValueError for a non-zero kernel status (names the input and row)."""
        d = self.n_inputs
        where = "" if row is None else f" in row {row}"
        if -d <= status <= -1:
            j = -status - 1
            return ValueError(f"input {j}{where} is not finite (value {obs[j]!r}); tile coding needs finite inputs")
        j = -status - d - 1
        return ValueError(
            f"integer input {j}{where} must be an integer in [0, {self.integer_inputs.get(j)}), got {obs[j]!r}"
        )

    def miniature(self) -> TileCoder:
        """A coder of the same kind with a handful of features: the same inputs, ranges, integer inputs, bias,
        offsets and hashing, each tiling group cut to one tiling at resolution 2 (hashed into at most 64
        tiles). Its :attr:`kernel_args` have this coder's types, so a tiny learner built on it compiles every
        kernel this coder's learners run: a live session warms up on it before its clock starts."""
        return TileCoder(
            self.ranges,
            [Tiling(g.inputs, 2, 1) for g in self.tilings],
            integer_inputs=self.integer_inputs,
            memory_size=None if self.memory_size is None else min(self.memory_size, 64),
            bias=self.bias,
            offsets=self.offsets,
            hash_seed=self.hash_seed,
        )

    def config(self) -> dict:
        """A JSON-serialisable description from which :meth:`from_config` rebuilds the coder."""
        return {
            "ranges": [list(r) for r in self.ranges],
            "tilings": [asdict(t) for t in self.tilings],
            "integer_inputs": {str(k): v for k, v in self.integer_inputs.items()},
            "memory_size": self.memory_size,
            "bias": self.bias,
            "offsets": self.offsets,
            "hash_seed": self.hash_seed,
        }

    @classmethod
    def from_config(cls, cfg: Mapping) -> TileCoder:
        """Rebuild a coder from :meth:`config` output."""
        return cls(
            cfg["ranges"],
            [Tiling(tuple(t["inputs"]), t["resolution"], t["n_tilings"]) for t in cfg["tilings"]],
            integer_inputs={int(k): int(v) for k, v in cfg.get("integer_inputs", {}).items()},
            memory_size=cfg.get("memory_size"),
            bias=cfg.get("bias", True),
            offsets=cfg.get("offsets", "asymmetric"),
            hash_seed=cfg.get("hash_seed", 0),
        )

    def __repr__(self) -> str:
        return f"TileCoder({json.dumps(self.config())}) -> {self.n_features} features, {self.n_active} active"

    def _as_obs(self, obs) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float64)
        if x.shape != (self.n_inputs,):
            raise ValueError(f"observation must have shape ({self.n_inputs},), got {x.shape}")
        return x
