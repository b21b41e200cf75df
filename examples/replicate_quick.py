"""A paper's replication in quick mode: Pilarski, Dick and Sutton 2013, one trial of 8 min at 30 Hz.

    python examples/replicate_quick.py [RUN_FOLDER]

Writes the run folder (report.html, the figures, metrics.json, config.json, checkpoints/) and prints the
summary and the paper's claims, as ``myolearn replicate pilarski2013 --quick --trials 1`` does. About 10 s.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from myolearn.papers import EXPERIMENTS

exp = EXPERIMENTS["pilarski2013"]
cfg = exp.configure(quick=True, trials=1)  # the quick protocol; a config.json path reruns an earlier run instead
out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="pilarski2013-"))
metrics = exp.run(cfg, out, progress=False)
held = sum(c["held"] for c in metrics["claims"])
print(f"{held} of {len(metrics['claims'])} claims held; report: {out / 'report.html'}")
print("checkpoints:", ", ".join(metrics["checkpoints"]))
