"""A Horde over a recording: record a live session, read it back, and learn GVFs of its signals in one pass.

    python examples/horde_over_recording.py [FOLDER]

1. Records 3 min (session time) of the 2013 preset on its simulated user into FOLDER/session (rosbag2/MCAP;
   default: a new temporary folder).
2. Reads the joint angles and the EMG back with ``Playback``.
3. Tile-codes (elbow, hand, ch1 - ch2, ch3 - ch4) and learns a Horde of six GVFs, the elbow and the hand at
   three time scales, over the recording in one compiled pass (``Horde.learn_batch``).
4. Compares each GVF's online normalised prediction P (1 - gamma) with the true discounted return computed
   from the recorded future (``discounted_returns``), over the second half of the recording.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from myolearn.features import TileCoder, Tiling
from myolearn.io import Playback
from myolearn.learn import GVF, Horde, discounted_returns
from myolearn.live.assembly import run_live

folder = (Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="horde-"))) / "session"
run_live(
    {
        "preset": "pilarski2013/direct-w-reactive",
        "duration": 180.0,
        "input": {"kind": "simulated", "speed": 20},
        "console": {"enabled": False},
        "record": {"path": str(folder)},
    },
    echo=lambda line: None,
)

tracks = Playback(folder).load()
joints, emg = tracks["/arm/joint_states"], tracks["/source/emg"]
elbow, hand = (joints.values[:, list(joints.labels).index(j)] for j in ("elbow", "hand"))
inputs = np.column_stack([elbow, hand, emg.values[:, 0], emg.values[:, 1]])
print(f"recording: {len(elbow)} steps at 30 Hz from {folder}")

coder = TileCoder(
    [(0.0, 1.6), (0.0, 1.0), (-1.0, 1.0), (-1.0, 1.0)], [Tiling((0, 1, 2, 3), n, 8) for n in (4, 9)], bias=True
)
gammas = (0.0, 0.9, 0.97)  # the next step, 10 steps (1/3 s), 33 steps (1.1 s)
gvfs = [GVF(f"{name} gamma={g}", g, 0.999, 0.3 / coder.n_active) for name in ("elbow", "hand") for g in gammas]
horde = Horde(coder.n_features, gvfs)
X = coder.indices_batch(inputs)
signals = np.column_stack([elbow] * len(gammas) + [hand] * len(gammas))
P = horde.learn_batch(X, signals[1:]) * (1 - horde.gamma)  # the cumulant of step t -> t+1 is the signal at t+1

half = slice(len(elbow) // 2, len(elbow) - 200)  # after 90 s of learning; the true return needs the recorded future
print(f"{'GVF':22s} {'RMSE vs true return':>20s} {'signal std':>11s}")
for i, g in enumerate(horde.gvfs):
    G = discounted_returns(signals[:, i], g.gamma) * (1 - g.gamma)
    rmse = float(np.sqrt(np.mean((P[half, i] - G[half]) ** 2)))
    print(f"{g.name:22s} {rmse:20.4f} {np.std(signals[half, i]):11.4f}")
