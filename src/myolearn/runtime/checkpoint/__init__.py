"""Checkpoints: one or several learners' states saved without pickle, written atomically.

File format (version 2): a NumPy ``.npz`` archive (a zip of ``.npy``
arrays, read back with ``allow_pickle=False``) holding each learner's state
arrays as ``<name>/<key>`` (``ac/W_rows``, ``horde/trace_val``), plus
``__meta__``: UTF-8 JSON bytes (a uint8 array) with

* ``format``: ``"myolearn-checkpoint"``, ``version``: 2, ``myolearn``: the package version;
* ``learners``: for each name, ``class`` (the learner's class name), ``params``
  (its ``params()``, from which it is rebuilt) and ``arrays``: for each state
  array its dtype, shape and SHA-256 of its bytes;
* ``extra``: anything the caller adds (for example the run's configuration).

A learner's weights are saved as the rows that were ever touched
(``W_rows``, ``W_vals``), so the 2011 actor-critic (185 MB of weights) after
500 steps is a file of about 100 kB. A learner saved on its own is named
``"learner"``. Version 1 (one learner: ``learner``, ``params`` and ``arrays``
at the top level of the metadata, its arrays under their own names, the
weights as a dense ``W``) is still read.

Writing goes to a temporary file in the same folder, is flushed and
fsync'ed, then renamed over the target (and the folder fsync'ed), so a crash
or a failed write (a full disk) leaves the previous checkpoint as it was.
Reading checks the zip's CRCs, the format and version, that the arrays are
those the metadata lists, their dtypes and shapes, their SHA-256 hashes and
the learners' parameters, and raises :class:`CheckpointError` naming the
file and what is wrong. A parameter a learner renamed since (its ``RENAMED``: the traces'
``trace_decay``, now ``trace_form``) is read under its new name, so an older file loads.
"""

from __future__ import annotations

from ..compatibility import compatibility
from .format import DEFAULT_NAME, FORMAT, SUPPORTED_VERSIONS, VERSION, CheckpointError
from .load import load_checkpoint, load_compatible, load_learners
from .read import read_checkpoint
from .write import save_checkpoint, save_states

__all__ = [
    "CheckpointError",
    "save_checkpoint",
    "save_states",
    "load_checkpoint",
    "load_learners",
    "load_compatible",
    "read_checkpoint",
    "compatibility",
    "FORMAT",
    "VERSION",
    "SUPPORTED_VERSIONS",
    "DEFAULT_NAME",
]
