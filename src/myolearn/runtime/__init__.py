"""Runtime support: checkpoints, and the fixed-rate loop with its watchdog."""

from .checkpoint import CheckpointError, load_checkpoint, read_checkpoint, save_checkpoint
from .loop import LATE_WAIT, FixedRateLoop, LoopStats

__all__ = ["CheckpointError", "save_checkpoint", "load_checkpoint", "read_checkpoint", "FixedRateLoop",
           "LoopStats", "LATE_WAIT"]
