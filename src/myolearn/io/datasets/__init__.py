"""Loaders for the public recordings in ``shared/data`` (see its README) and for generic CSV.

Every loader returns a :class:`~myolearn.io.Recording` and raises
:class:`~myolearn.io.RecordingError` naming the file (and line) it cannot
parse. Lines it skips on purpose are counted in the metadata.

:func:`data_root` finds the folder: ``$MYOLEARN_DATA`` or ``../shared/data``
beside the checkout.
"""

from __future__ import annotations

from ._common import data_root
from .bento import load_bento_log
from .dymnz import load_dymnz
from .generic import load_csv
from .jhu import load_jhu_ntx
from .libemg import LIBEMG_CLASSES, load_libemg_onesubject, load_libemg_reference, load_libemg_stream
from .matlab import load_mythesis, load_ninapro
from .myo import MYO_GESTURES, load_myo_readings, load_myo_session

__all__ = [
    "data_root",
    "load_dymnz",
    "load_myo_readings",
    "load_myo_session",
    "load_ninapro",
    "load_mythesis",
    "load_jhu_ntx",
    "load_libemg_onesubject",
    "load_libemg_stream",
    "load_libemg_reference",
    "load_bento_log",
    "load_csv",
    "LIBEMG_CLASSES",
    "MYO_GESTURES",
]
