"""The examples (``examples/*.py``) run from a fresh clone and say what they did: each in its own interpreter,
with a generous timeout, writing into a temporary folder."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from myolearn.runtime import load_learners

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
TIMEOUT = 600  # s: minutes on a loaded 2-core CI host (about 6, 3 and 18 s on an idle one)


def run_example(name: str, folder: Path) -> str:
    r = subprocess.run(
        [sys.executable, str(EXAMPLES / name), str(folder)],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        cwd=folder.parent,
    )
    assert r.returncode == 0, f"{name} exited {r.returncode}:\n{r.stdout}\n{r.stderr}"
    return r.stdout


def test_every_example_has_a_test():
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(
        ["replicate_quick.py", "live_simulated.py", "horde_over_recording.py"]
    )


@pytest.mark.slow
def test_replicate_quick(tmp_path):
    out = run_example("replicate_quick.py", tmp_path / "run")
    assert "claims:" in out and "claims held; report:" in out
    for f in ("report.html", "metrics.json", "config.json", "checkpoints/w-predictive-acrl.npz"):
        assert (tmp_path / "run" / f).is_file(), f


@pytest.mark.slow
def test_live_simulated(tmp_path):
    out = run_example("live_simulated.py", tmp_path / "live")
    ac = load_learners(tmp_path / "live" / "goal.npz")["actor_critic"]
    assert ac.steps == 1000  # 5 s at 200 Hz
    assert "stopped by: its duration" in out and f"took {ac.steps} steps" in out


@pytest.mark.slow
def test_horde_over_recording(tmp_path):
    out = run_example("horde_over_recording.py", tmp_path / "horde")
    assert (tmp_path / "horde" / "session" / "session.json").is_file()
    assert "recording: 5400 steps at 30 Hz" in out  # 3 min at 30 Hz
    rows = [line.split() for line in out.splitlines() if line.startswith(("elbow gamma", "hand gamma"))]
    assert len(rows) == 6
    rmse, std = np.array([float(r[-2]) for r in rows]), np.array([float(r[-1]) for r in rows])
    assert (rmse < 0.5 * std).all()  # every GVF predicts its return far better than the signal's spread
