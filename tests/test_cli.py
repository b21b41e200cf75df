"""The command line: help, errors, the benchmark JSON, the demo."""

from __future__ import annotations

import json
import statistics
import subprocess
import sys

import pytest

from myolearn.cli import main


def run(*args):
    return subprocess.run([sys.executable, "-m", "myolearn.cli", *args], capture_output=True, text=True)


def test_help_lists_subcommands():
    r = run("--help")
    assert r.returncode == 0
    for cmd in ("bench", "demo", "replicate"):
        assert cmd in r.stdout


def test_no_command_prints_help(capsys):
    assert main([]) == 2
    assert "COMMAND" in capsys.readouterr().out


def test_unknown_benchmark_is_a_clear_error(capsys):
    assert main(["bench", "--only", "nope", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "unknown benchmark" in err and "ac2011_step" in err


@pytest.mark.slow
def test_bench_writes_json(tmp_path):
    out = tmp_path / "b.json"
    r = run("bench", "--quick", "--only", "ac2011_step", "--only", "memory_ac2011", "--json", str(out), "--no-progress")
    assert r.returncode == 0, r.stderr
    data = json.loads(out.read_text())
    figs = {f["name"]: f for f in data["figures"]}
    assert set(figs) == {"ac2011_step", "memory_ac2011"}
    for f in figs.values():
        for key in ("name", "unit", "median", "min", "max", "target", "passed"):
            assert key in f
    assert figs["ac2011_step"]["baseline"]["median"] > 0 and figs["ac2011_step"]["ratio"] > 1
    assert figs["ac2011_step"]["details"]["features"] == 4_636_426
    assert figs["memory_ac2011"]["details"]["weight_bytes"] == 4_636_426 * 5 * 8


@pytest.mark.slow
def test_recording_benchmark_writes_and_reads_back_every_message(tmp_path):
    """The recording figure's runs: every message handed to the writer process is read back."""
    out = tmp_path / "b.json"
    r = run("bench", "--quick", "--only", "recording_200hz_camera_30fps_overruns", "--json", str(out), "--no-progress")
    assert r.returncode == 0, r.stderr
    fig = json.loads(out.read_text())["figures"][0]
    d = fig["details"]
    assert len(d["runs"]) == len(d["without_recording"]) == len(d["sleeping_loop"]) == 2
    overruns = [r["overruns"] for r in d["runs"]]
    assert (fig["median"], fig["min"], fig["max"]) == (statistics.median(overruns), min(overruns), max(overruns))
    assert all(r["spin_ms"] == 3.5 for r in (*d["runs"], *d["without_recording"]))
    assert all(r["spin_ms"] == 0 for r in (*d["sleeping_loop"], d["defaults"]))
    assert all(0 <= r["late_wait_overruns"] <= r["overruns"] for r in (*d["runs"], *d["sleeping_loop"]))
    for run_ in (*d["runs"], *d["sleeping_loop"], d["defaults"]):
        assert run_["messages_read_back"] == run_["messages_written"] > 0 and run_["watchdog_stop"] is None
        assert 60 <= run_["frames"] <= 91 and run_["MB_per_s"] > 15  # 3 s of 30 fps 640 x 480 RGB (less if missed)
        assert run_["writer_faults_per_s"] < 2000 and 0 < run_["writer_cpu_fraction"] < 1  # ~17,000/s untuned
    assert all(r["steps"] > 500 and "messages_written" not in r for r in d["without_recording"])


@pytest.mark.slow
def test_demo_runs_the_2013_comparison(tmp_path):
    r = run("demo", "--quick", "--trials", "1", "--out", str(tmp_path / "demo"), "--no-progress")
    assert r.returncode == 0, r.stderr
    assert "Direct W-Predictive" in r.stdout and "claims:" in r.stdout
    for f in (
        "report.html",
        "metrics.json",
        "config.json",
        "learning_curves_online.png",
        "boxplots_offline.png",
        "wrist_trajectories.png",
        "anticipation.png",
    ):
        assert (tmp_path / "demo" / f).exists(), f


def test_replicate_errors_are_clear(tmp_path, capsys):
    assert main(["replicate", "pilarski2013", "--data", str(tmp_path / "nope")]) == 2
    assert "no such folder" in capsys.readouterr().err
    bad = tmp_path / "c.json"
    for text, said in (
        ('{"experiment": "pilarski2013", "trails": 3}', "config key 'trails': unknown key"),
        ('{"experiment": "vasan2017"}', "configures another experiment, not 'pilarski2013'"),
        ("[1, 2]", "must be a JSON object, not a JSON array"),
        ('{"trials": -1}', "config key 'trials': input should be greater than or equal to 1"),
        ('{"trials": "4"}', "config key 'trials': input should be a valid integer"),
    ):
        bad.write_text(text)
        assert main(["replicate", "pilarski2013", "--config", str(bad)]) == 2
        err = capsys.readouterr().err
        assert said in err and len(err.strip().splitlines()) == 1, err


def test_an_earlier_run_is_not_overwritten_without_force(tmp_path, capsys):
    (tmp_path / "metrics.json").write_text("{}")  # a folder holding a run
    assert main(["replicate", "pilarski2013", "--quick", "--out", str(tmp_path), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert str(tmp_path) in err and "--force" in err
    assert (tmp_path / "metrics.json").read_text() == "{}"  # untouched


def test_participant_flags_are_refused_where_an_experiment_has_none(capsys):
    assert main(["replicate", "pilarski2013", "--quick", "--participant", "12345", "--no-progress"]) == 2
    assert "--participant" in capsys.readouterr().err
