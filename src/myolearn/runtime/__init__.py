"""Runtime support: checkpoints, the fixed-rate loop with its watchdog, and live sessions (:mod:`.live`)."""

from .checkpoint import (
    VERSION,
    CheckpointError,
    compatibility,
    load_checkpoint,
    load_compatible,
    load_learners,
    read_checkpoint,
    save_checkpoint,
)
from .loop import LATE_WAIT, FixedRateLoop, LoopStats

__all__ = [
    "CheckpointError",
    "save_checkpoint",
    "load_checkpoint",
    "load_learners",
    "load_compatible",
    "compatibility",
    "read_checkpoint",
    "VERSION",
    "FixedRateLoop",
    "LoopStats",
    "LATE_WAIT",
]
