"""The registry of papers (in the manner of Gymnasium's ``register``): each paper registers once.

    from myolearn.papers import register, Paper
    register(MyPaper())          # its replication and presets are then known to every command

A name taken, a preset outside the paper's prefix or a preset name taken is
refused. :data:`EXPERIMENTS` and :data:`PRESETS` are views of the registry
(a paper registered later shows in both). ``myolearn live``'s configuration
reads the presets once, when :mod:`myolearn.live` is first imported: a paper
with presets registered after that is registered with a RuntimeWarning saying
so (register it first).
"""

from __future__ import annotations

import dataclasses
import sys
import warnings
from collections.abc import Iterator, Mapping

from .base import Paper, Preset
from .experiment import Experiment

__all__ = ["register", "paper", "PAPERS", "PRESETS", "EXPERIMENTS", "preset", "experiment"]

#: the registered papers by name
PAPERS: dict[str, Paper] = {}
_PRESETS: dict[str, Preset] = {}


def register(p: Paper) -> Paper:
    """Register a paper (its presets with it); returns it. ValueError for a name or preset already taken, or a
    preset named outside ``<paper name>/``; TypeError for what is not a :class:`Paper`; a RuntimeWarning for
    presets that ``myolearn live`` will not know (:mod:`myolearn.live` imported already)."""
    if not isinstance(p, Paper):
        raise TypeError(f"register() takes a myolearn.papers.Paper, not {type(p).__name__}")
    if p.name in PAPERS:
        raise ValueError(f"a paper named {p.name!r} is registered already")
    presets = tuple(dataclasses.replace(s, the_paper=p) for s in p.presets)
    seen: set[str] = set()
    for s in presets:
        if s.paper != p.name or not s.name.startswith(p.name + "/"):
            raise ValueError(f"the preset {s.name!r} of the paper {p.name!r} must be named {p.name}/<slug>")
        if s.name in _PRESETS or s.name in seen:  # by another paper, or twice by this one
            raise ValueError(f"a preset named {s.name!r} is registered already")
        seen.add(s.name)
    PAPERS[p.name] = p
    _PRESETS.update({s.name: s for s in presets})
    if presets and hasattr(sys.modules.get("myolearn.live.config"), "PRESET_NAMES"):  # read from here already
        warnings.warn(
            f"the paper {p.name!r} is registered after myolearn.live was imported: myolearn live does not know "
            f"its presets ({', '.join(s.name for s in presets)}); register it before importing myolearn.live",
            RuntimeWarning,
            stacklevel=2,
        )
    return p


def paper(name: str) -> Paper:
    """The registered paper called ``name`` (ValueError listing the names otherwise)."""
    try:
        return PAPERS[name]
    except KeyError:
        raise ValueError(f"unknown paper {name!r}; the papers are: {', '.join(PAPERS)}") from None


class _Presets(Mapping[str, Preset]):
    """Every registered paper's presets by name."""

    def __getitem__(self, name: str) -> Preset:
        return _PRESETS[name]

    def __iter__(self) -> Iterator[str]:
        return iter(_PRESETS)

    def __len__(self) -> int:
        return len(_PRESETS)


class _Experiments(Mapping[str, Experiment]):
    """Every registered paper's replication by name (the paper's module imported only when used)."""

    def __getitem__(self, name: str) -> Experiment:
        if name not in PAPERS:
            raise KeyError(name)
        return Experiment(PAPERS[name])

    def __iter__(self) -> Iterator[str]:
        return iter(PAPERS)

    def __len__(self) -> int:
        return len(PAPERS)


#: the presets by name, ``<paper>/<slug>``
PRESETS: Mapping[str, Preset] = _Presets()
#: the replications by name
EXPERIMENTS: Mapping[str, Experiment] = _Experiments()


def preset(name: str) -> Preset:
    """The preset called ``name`` (ValueError listing the names otherwise)."""
    try:
        return _PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown preset {name!r}; the presets are: {', '.join(_PRESETS)}") from None


def experiment(name: str) -> Experiment:
    """The replication called ``name`` (ValueError listing the names otherwise)."""
    if name not in PAPERS:
        raise ValueError(f"unknown experiment {name!r}; choose one of {', '.join(PAPERS)}")
    return Experiment(PAPERS[name])
