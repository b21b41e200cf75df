"""Experiments: the papers' replications, their presets for live sessions, and the benchmarks.

Where things are:

* one module per paper's replication: :mod:`.pilarski2011`,
  :mod:`.pilarski2013`, :mod:`.vasan2017`; each is a configuration model and
  a :class:`~myolearn.experiments.driver.Replication` (its simulate, analyse,
  tables, figures and summary steps), run by the one template in
  :mod:`.driver`, which owns the progress bar, ``quick()``, the seed scheme,
  the checkpoints and the report;
* :mod:`.presets`: the papers' systems (tile coders, learners, live parts),
  defined once for the replications, the benchmarks and ``myolearn live``;
* :mod:`.live`: a live session's configuration and its building;
* :mod:`.bench` and ``bench_*``: the benchmarks; :mod:`.baselines`: the dense
  baseline they compare with.

:data:`EXPERIMENTS` lists the replications by name (``pilarski2011``,
``pilarski2013``, ``vasan2017``), each module imported only when used::

    exp = EXPERIMENTS["pilarski2013"]
    cfg = exp.configure("runs/earlier/config.json", seed=3)   # or exp.configure(quick=True)
    metrics = exp.run(cfg, "runs/again", progress=False)

Every replication's configuration is a :class:`ReplicationConfig` (a
:class:`~myolearn.config.ConfigModel`: unknown keys, wrong types and
out-of-range values are refused with the key's path). Its ``experiment`` key
names the replication; ``config.json`` carries it, and a configuration of
another replication is refused.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import ConfigError
from .driver import (
    CHECKPOINT_FOLDER,
    CHECKPOINT_HEADING,
    SEED_STRIDE,
    Replication,
    ReplicationConfig,
    Run,
    checkpoint_name,
    checkpoint_rows,
    save_learners,
)

__all__ = [
    "EXPERIMENTS",
    "Experiment",
    "Replication",
    "ReplicationConfig",
    "Run",
    "experiment",
    "save_learners",
    "checkpoint_name",
    "checkpoint_rows",
    "CHECKPOINT_FOLDER",
    "CHECKPOINT_HEADING",
    "SEED_STRIDE",
]


@dataclass(frozen=True)
class Experiment:
    """One replication in the table: its ``name`` and the ``module`` that defines ``REPLICATION``.

    The module is imported on first use of ``replication``, ``config``,
    ``title`` or ``run`` (the command line lists the names without importing it).
    """

    name: str
    module: str

    @property
    def replication(self) -> Replication:
        """The module's :class:`~myolearn.experiments.driver.Replication` (its steps and the template)."""
        rep = importlib.import_module(self.module).REPLICATION
        if rep.name != self.name:
            raise RuntimeError(f"{self.module}.REPLICATION is {rep.name!r}, not {self.name!r}")
        return rep

    @property
    def config(self) -> type[ReplicationConfig]:
        """The configuration model (``config.model_json_schema()`` is its JSON Schema)."""
        return self.replication.config

    @property
    def title(self) -> str:
        """The report's title: the paper and what is replicated."""
        return self.replication.title

    def run(
        self,
        cfg: ReplicationConfig,
        out: str | os.PathLike,
        progress: bool = True,
        echo: Callable[[str], Any] = print,
        force: bool = False,
        workers: int = 1,
    ) -> dict[str, Any]:
        """Run the protocol, write the report, figures, ``metrics.json``, ``config.json`` and
        ``checkpoints/`` into ``out`` (an earlier run there is refused unless ``force``), its trials on
        ``workers`` processes where it has independent trials; returns the metrics (:meth:`Replication.run`)."""
        return self.replication.run(cfg, out, progress=progress, echo=echo, force=force, workers=workers)

    def configure(
        self,
        path: str | os.PathLike | None = None,
        *,
        quick: bool = False,
        seed: int | None = None,
        trials: int | None = None,
        data: str | os.PathLike | None = None,
        participant: str | None = None,
        all_participants: bool = False,
    ) -> ReplicationConfig:
        """The configuration of ``myolearn replicate``: a ``config.json`` (``path``), else the quick or the
        paper's protocol, then the command line's ``seed``, ``trials``, ``data``, ``participant`` and
        ``all_participants`` on top (the last two: configuration keys of the experiments that have them).

        Raises :class:`~myolearn.config.ConfigError` naming the file and the key
        (an unknown key, a wrong type, an out-of-range value, a configuration
        of another experiment, a JSON value that is not an object), and
        ``FileNotFoundError`` for a ``data`` folder that does not exist.
        """
        cls = self.config
        if path is not None:
            cfg = cls.load(path)
        else:
            cfg = cls.quick() if quick else cls()
        updates: dict[str, Any] = {}
        if seed is not None:
            updates["seed"] = seed
        if trials is not None:
            updates["trials"] = trials
        if data is not None:
            if not Path(data).is_dir():
                raise FileNotFoundError(f"--data {data}: no such folder")
            updates["data"] = str(data)
        if participant is not None:
            updates["participant"] = participant
        if all_participants:
            updates["all_participants"] = True
        if not updates:
            return cfg
        try:
            return cfg.with_updates(**updates)
        except ConfigError as e:  # name the flag, not only the key
            flag = {
                "seed": "--seed",
                "trials": "--trials",
                "data": "--data",
                "participant": "--participant",
                "all_participants": "--participants",
            }.get(e.key or "", "")
            raise ConfigError(f"{flag + ': ' if flag else ''}{e}", e.key) from None


#: the replications by name; a fourth paper is its module and one line here
EXPERIMENTS: dict[str, Experiment] = {
    e.name: e
    for e in (
        Experiment("pilarski2011", f"{__name__}.pilarski2011"),
        Experiment("pilarski2013", f"{__name__}.pilarski2013"),
        Experiment("vasan2017", f"{__name__}.vasan2017"),
    )
}


def experiment(name: str) -> Experiment:
    """The replication called ``name`` (ValueError listing the names otherwise)."""
    try:
        return EXPERIMENTS[name]
    except KeyError:
        raise ValueError(f"unknown experiment {name!r}; choose one of {', '.join(EXPERIMENTS)}") from None
