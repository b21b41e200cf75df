"""Experiments: the papers' replications, their presets for live sessions, and the benchmarks.

:data:`EXPERIMENTS` lists the replications by name (``pilarski2011``,
``pilarski2013``, ``vasan2017``); each entry gives the configuration model,
the run function and a title, imported only when used::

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
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from pydantic import field_validator
from pydantic_core import PydanticCustomError

from ..config import ConfigError, ConfigModel, load_config

__all__ = ["EXPERIMENTS", "Experiment", "ReplicationConfig", "experiment", "save_learners", "checkpoint_name",
           "CHECKPOINT_FOLDER"]

P = TypeVar("P", bound=ConfigModel)
R = TypeVar("R", bound="ReplicationConfig")
#: the run folder's subfolder holding the trained learners
CHECKPOINT_FOLDER = "checkpoints"
#: the report's heading of the checkpoints' table
CHECKPOINT_HEADING = ("Checkpoints: the trained learners (live: myolearn live --preset PRESET with "
                      "\"controller\": {\"checkpoint\": FILE})")


class ReplicationConfig(ConfigModel):
    """Base of the replications' configurations: the ``experiment`` name, and validated updates.

    Each subclass declares ``experiment: Literal["<name>"] = "<name>"`` and
    its protocol's fields; the learners' parameters come from the presets'
    models (the same models as a live session's).
    """

    experiment: str

    @field_validator("experiment", mode="before")
    @classmethod
    def _this_experiment(cls, v: Any) -> Any:
        want = cls.model_fields["experiment"].default
        if v != want:
            raise PydanticCustomError("experiment", f"configures another experiment, not {want!r}")
        return v

    @classmethod
    def load(cls: type[R], source: str | os.PathLike | Mapping[str, Any] | ConfigModel, *,
             overrides: Mapping[str, Any] | None = None) -> R:
        """Read a configuration (a ``config.json``, a mapping, a model): :func:`myolearn.config.load_config`."""
        return load_config(cls, source, overrides=overrides)

    def with_updates(self: R, **changes: Any) -> R:
        """A copy with ``changes`` applied, validated like a file (:class:`~myolearn.config.ConfigError` if not)."""
        return load_config(type(self), {**self.to_json(), **changes})

    def part(self, model: type[P]) -> P:
        """This configuration's values of ``model``'s fields, as a ``model`` (for example the live
        controller's learner parameters: ``cfg.part(AC2011Params)``)."""
        return model.model_validate({k: getattr(self, k) for k in model.model_fields})


@dataclass(frozen=True)
class Experiment:
    """One replication: ``config`` (its model), ``run(cfg, out, progress, echo)`` and ``title``.

    The module is imported on first use of ``config`` or ``run``.
    """

    name: str
    title: str
    module: str
    config_name: str
    run_name: str

    def _module(self) -> Any:
        return importlib.import_module(self.module)

    @property
    def config(self) -> type[ReplicationConfig]:
        """The configuration model (``config.model_json_schema()`` is its JSON Schema)."""
        return getattr(self._module(), self.config_name)

    def run(self, cfg: ReplicationConfig, out: str | os.PathLike, progress: bool = True,
            echo: Callable[[str], Any] = print) -> dict[str, Any]:
        """Run the protocol, write the report, figures, ``metrics.json``, ``config.json`` and
        ``checkpoints/`` into ``out``; returns the metrics."""
        if not isinstance(cfg, self.config):
            raise TypeError(f"{self.name} runs a {self.config.__name__}, not a {type(cfg).__name__}")
        return getattr(self._module(), self.run_name)(cfg, out, progress=progress, echo=echo)

    def configure(self, path: str | os.PathLike | None = None, *, quick: bool = False, seed: int | None = None,
                  trials: int | None = None, data: str | os.PathLike | None = None) -> ReplicationConfig:
        """The configuration of ``myolearn replicate``: a ``config.json`` (``path``), else the quick or the
        paper's protocol, then the command line's ``seed``, ``trials`` and ``data`` on top.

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
        if not updates:
            return cfg
        try:
            return cfg.with_updates(**updates)
        except ConfigError as e:  # name the flag, not only the key
            flag = {"seed": "--seed", "trials": "--trials", "data": "--data"}.get(e.key or "", "")
            raise ConfigError(f"{flag + ': ' if flag else ''}{e}", e.key) from None


EXPERIMENTS: dict[str, Experiment] = {e.name: e for e in (
    Experiment("pilarski2011", "Pilarski et al. 2011: actor-critic control of the Smart Arm from EMG",
               f"{__name__}.pilarski2011", "Config2011", "run_2011"),
    Experiment("pilarski2013", "Pilarski, Dick and Sutton 2013: prediction learning for multi-joint control",
               f"{__name__}.pilarski2013", "Config2013", "run_2013"),
    Experiment("vasan2017", "Vasan and Pilarski: context-aware learning from demonstration",
               f"{__name__}.vasan2017", "ConfigVasan", "run_vasan"),
)}


def experiment(name: str) -> Experiment:
    """The replication called ``name`` (ValueError listing the names otherwise)."""
    try:
        return EXPERIMENTS[name]
    except KeyError:
        raise ValueError(f"unknown experiment {name!r}; choose one of {', '.join(EXPERIMENTS)}") from None


# ---------------------------------------------------------------------------- checkpoints of a run
def checkpoint_name(file: str, trial: int) -> str:
    """The checkpoint file of trial ``trial`` (0-based): ``goal.npz`` for the first, ``goal-trial2.npz``, ..."""
    if trial == 0:
        return file
    stem, dot, ext = file.rpartition(".")
    return f"{stem}-trial{trial + 1}{dot}{ext}"


def save_learners(out: str | os.PathLike, file: str, learners: Mapping[str, Any], extra: Mapping[str, Any]) -> str:
    """Save ``learners`` (name -> learner, the names a live preset's ``learners(cfg)`` gives) to
    ``out/checkpoints/file`` through :func:`myolearn.runtime.save_checkpoint`; returns ``file``.

    ``extra`` (JSON) goes into the checkpoint's metadata: what was trained, on
    what, and the run's configuration.
    """
    from ..runtime import save_checkpoint

    folder = Path(out) / CHECKPOINT_FOLDER
    folder.mkdir(parents=True, exist_ok=True)
    save_checkpoint(folder / file, dict(learners), extra=dict(extra))
    return file


def checkpoint_rows(saved: Mapping[str, Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The report's table of a run's checkpoints (``saved``: file -> its description)."""
    return [{"file": f"{CHECKPOINT_FOLDER}/{f}", "live preset": d.get("preset") or "(none)",
             "learners": ", ".join(d.get("learners", ())),
             **{k: v for k, v in d.items() if k not in ("preset", "learners")}} for f, d in saved.items()]
