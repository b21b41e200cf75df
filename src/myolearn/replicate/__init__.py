"""The generic machinery of a replication: one driver owns the loop of every paper's experiment.

:mod:`.driver` holds the template (:class:`Replication`: its simulate,
analyse, tables, figures and summary steps; the progress bar, ``quick()``,
the seed scheme, the checkpoints and the report) and the configuration
base (:class:`ReplicationConfig`: unknown keys, wrong types and
out-of-range values are refused with the key's path; its ``experiment`` key
names the replication and a configuration of another one is refused);
:mod:`.trial_pool` runs independent trials on several processes.

The replications themselves are the papers' (:mod:`myolearn.papers`), found
by name through the registry::

    from myolearn.papers import EXPERIMENTS
    exp = EXPERIMENTS["pilarski2013"]
    cfg = exp.configure("runs/earlier/config.json", seed=3)   # or exp.configure(quick=True)
    metrics = exp.run(cfg, "runs/again", progress=False)
"""

from __future__ import annotations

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
    "Replication",
    "ReplicationConfig",
    "Run",
    "save_learners",
    "checkpoint_name",
    "checkpoint_rows",
    "CHECKPOINT_FOLDER",
    "CHECKPOINT_HEADING",
    "SEED_STRIDE",
]
