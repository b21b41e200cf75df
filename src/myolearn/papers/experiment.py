"""A paper's replication by name, as ``myolearn replicate`` runs it: its configuration, then the run."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..config import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    from ..replicate.driver import Replication, ReplicationConfig
    from .base import Paper

__all__ = ["Experiment"]


@dataclass(frozen=True)
class Experiment:
    """A registered paper's replication: configure and run it.

    The paper's replication module is imported on first use of
    ``replication``, ``config``, ``title`` or ``run`` (the command line lists
    the names without importing it).
    """

    paper: Paper

    @property
    def name(self) -> str:
        return self.paper.name

    @property
    def module(self) -> str:
        """The module that defines the paper's ``REPLICATION``."""
        return self.paper.replication_module

    @property
    def replication(self) -> Replication:
        """The paper's :class:`~myolearn.replicate.driver.Replication` (its steps and the template)."""
        return self.paper.replication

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
