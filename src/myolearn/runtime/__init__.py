"""Runtime support: checkpoints (and, later, the fixed-rate loop and watchdog)."""

from .checkpoint import CheckpointError, load_checkpoint, read_checkpoint, save_checkpoint

__all__ = ["CheckpointError", "save_checkpoint", "load_checkpoint", "read_checkpoint"]
