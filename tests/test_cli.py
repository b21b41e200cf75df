"""The command line: help, errors, the benchmark JSON, the demo."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from myolearn.cli import main


def run(*args):
    return subprocess.run([sys.executable, "-m", "myolearn.cli", *args], capture_output=True, text=True)


def test_help_lists_subcommands():
    r = run("--help")
    assert r.returncode == 0
    for cmd in ("bench", "demo"):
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
    r = run("bench", "--quick", "--only", "ac2011_step", "--only", "memory_ac2011", "--json", str(out),
            "--no-progress")
    assert r.returncode == 0, r.stderr
    data = json.loads(out.read_text())
    figs = {f["name"]: f for f in data["figures"]}
    assert set(figs) == {"ac2011_step", "memory_ac2011"}
    for f in figs.values():
        for key in ("name", "unit", "median", "min", "max", "target", "passed"):
            assert key in f
        assert f["min"] <= f["median"] <= f["max"]
    assert figs["ac2011_step"]["baseline"]["median"] > 0 and figs["ac2011_step"]["ratio"] > 1
    assert figs["ac2011_step"]["details"]["features"] == 4_636_426
    assert figs["memory_ac2011"]["details"]["weight_bytes"] == 4_636_426 * 5 * 8


@pytest.mark.slow
def test_demo_runs():
    r = run("demo", "--rounds", "1")
    assert r.returncode == 0, r.stderr
    assert "4,636,426 features" in r.stdout and "on target" in r.stdout
