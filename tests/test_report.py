"""The reports' common parts (issue 12): a run folder that holds another run is refused without --force, the
"paper / here" table each report opens with, the provenance and the quick-run label."""

from __future__ import annotations

import pytest

from myolearn.papers.pilarski2011.replication import Pilarski2011Config
from myolearn.papers.pilarski2013.replication import Pilarski2013Config
from myolearn.papers.vasan2017.replication import Vasan2017Config


def test_an_existing_run_folder_is_refused_without_force(tmp_path):
    from myolearn.report.html import prepare_out

    out = tmp_path / "run"
    assert prepare_out(out) == out and not out.exists()  # a new folder: made by the run itself
    out.mkdir()
    assert prepare_out(out) == out  # an empty folder is no run
    (out / "notes.txt").write_text("mine")
    assert prepare_out(out) == out  # nor is a folder of other files
    for f in ("report.html", "metrics.json", "tracking_goal.png"):
        (out / f).write_text("an earlier run")
    (out / "checkpoints").mkdir()
    (out / "checkpoints" / "goal.npz").write_bytes(b"x")
    with pytest.raises(FileExistsError) as e:
        prepare_out(out)
    assert str(e.value) == (
        f"--out {out}: holds another run (report.html, metrics.json, checkpoints); give "
        "--force to replace it, or another folder"
    )
    assert (out / "report.html").exists()  # refused: nothing touched
    prepare_out(out, force=True)
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]  # the earlier run's files gone, the rest kept
    (tmp_path / "file").write_text("")
    with pytest.raises(FileExistsError, match="a file, not a folder"):
        prepare_out(tmp_path / "file", force=True)


def test_the_paper_here_table():
    from myolearn.report.html import paper_here_rows

    claims = [
        {
            "claim": "a",
            "held": True,
            "values": {"paper": "~2.5 min", "threshold": "<= 3 min", "here": 2.1, "note": "x"},
        },
        {"claim": "b", "held": False, "values": {"on_target": [0.1, 0.2]}},
    ]
    assert paper_here_rows(claims) == [
        {"claim": "a", "paper": "~2.5 min", "threshold": "<= 3 min", "here": 2.1, "held": "held"},
        {
            "claim": "b",
            "paper": "(not stated)",
            "threshold": "(none)",
            "here": {"on_target": [0.1, 0.2]},
            "held": "not held",
        },
    ]


def test_provenance_and_the_quick_label():
    import subprocess
    from pathlib import Path

    from myolearn import __version__
    from myolearn.report.html import QUICK_LABEL, is_quick, provenance, quick_label

    p = provenance(["myolearn", "replicate", "vasan2017", "--quick"], quick=True)
    assert p["version"] == __version__ and p["command"] == "myolearn replicate vasan2017 --quick" and p["quick"]
    head = subprocess.run(
        ["git", "-C", str(Path(__file__).parent), "rev-parse", "HEAD"], capture_output=True, text=True
    )
    assert p["commit"] == (head.stdout.strip() if head.returncode == 0 else None)  # git's own answer
    assert p["date"].endswith("+00:00") and p["date"][:4].isdigit()
    assert (
        is_quick(Pilarski2013Config.quick())
        and is_quick(Pilarski2013Config.quick(seed=4))
        and not is_quick(Pilarski2013Config())
    )
    assert is_quick(Pilarski2011Config(goal_steps=1000)) and not is_quick(Vasan2017Config(seed=2))
    claims = [{"claim": "x", "held": True, "values": {}}]
    assert quick_label(claims, True)[0]["claim"] == QUICK_LABEL + "x" and quick_label(claims, False) == claims
