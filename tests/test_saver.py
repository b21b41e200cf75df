"""The console's saves: exact (the learners' state at the request, bit for bit), coalesced, learning held and
given back; the loop never forks (the writer is a process started before the clock)."""

from __future__ import annotations

import math
import shutil
import sys

import numpy as np
import pytest

from myolearn.live.assembly import build_session, load_live_config
from myolearn.runtime import load_learners
from myolearn.runtime.checkpoint import read_checkpoint
from myolearn.runtime.live.base import Command, Hook

QUIET = {"console": {"enabled": False}, "loop": {"watchdog_periods": 1000}}


class _Saves(Hook):
    """Asks for saves at given steps; keeps the learners' states at each request and a copy of each file
    the writer finishes (the end's checkpoint overwrites the path)."""

    name = "saves"

    def __init__(self, session_ref, at: dict[int, int], out) -> None:
        self.ref, self.at, self.out = session_ref, at, out
        self.n = 0
        self.states: list[dict] = []
        self.files: list = []
        self.learning: list[bool] = []

    def step(self, t, values):
        self.n += 1
        self.learning.append(bool(self.ref[0].controller.learning))

    def poll(self):
        k = self.at.get(self.n, 0)
        if not k:
            return []
        s = self.ref[0]
        if not (s._saver is not None and s._saver.busy):
            self.states.append({name: learner.get_state() for name, learner in s.controller.learners.items()})
        return [Command("save", None) for _ in range(k)]

    def event(self, t, text):
        if text.startswith("checkpoint saved: "):
            dst = self.out / f"snap{len(self.files)}.npz"
            shutil.copy(text.split(": ", 1)[1], dst)
            self.files.append(dst)


def _run(tmp_path, preset, per_step, at, duration, extra=None, direct=False):
    cfg = load_live_config(
        {
            **QUIET,
            "preset": preset,
            "duration": duration,
            "input": {"kind": "simulated", "speed": 4.0},
            "save": str(tmp_path / "ck.npz"),
            **(extra or {}),
        }
    )
    ref = [None]
    hook = _Saves(ref, at, tmp_path)
    s = build_session(cfg, hooks=[hook], echo=lambda *_: None)
    s.save_bytes_per_step, s.save_direct = per_step, direct
    ref[0] = s
    r = s.run()
    return s, r, hook


@pytest.mark.parametrize("direct", [True, False], ids=["the writer reads", "the loop copies"])
@pytest.mark.parametrize(
    "preset,per_step,extra",
    [
        ("vasan2017/lfd", 4096, None),
        ("pilarski2011/goal", 8 << 20, None),
        ("pilarski2013/w-predictive-acrl", 8 << 20, {"controller": {"prelearning_s": 0.5}}),
    ],
)
def test_a_save_is_the_learners_state_at_its_request_bit_for_bit(tmp_path, preset, per_step, extra, direct):
    s, r, hook = _run(tmp_path, preset, per_step, {40: 1}, 3.0, extra, direct)
    assert r.ok and len(hook.files) == 1 and len(hook.states) == 1, r.summary
    assert r.summary["saves"]["mode"] == ("direct" if direct else "slices"), s._saver.why_not_direct
    want = hook.states[0]
    _, got = read_checkpoint(hook.files[0])
    assert set(got) == set(want)
    for name in want:
        assert set(got[name]) == set(want[name]), name
        for key, a in want[name].items():
            b = got[name][key]
            assert b.dtype == a.dtype and b.shape == a.shape and np.array_equal(a, b), f"{name}/{key}"
    resumed = load_learners(hook.files[0])  # resumes bit for bit: the restored learners give the same state
    for name, learner in resumed.items():
        for key, a in learner.get_state().items():
            assert np.array_equal(a, want[name][key]), f"{name}/{key} after loading"
    held = r.summary["saves"]["held_steps"]
    if not direct:  # the request's step, then one a slice but the last
        assert held == math.ceil(sum(x.W.nbytes for x in s.controller.learners.values()) / per_step)
    assert held >= 1 and r.summary["saves"]["written"] == 1
    # learning held from the request's step (index 40: 40 steps were done) for `held` steps, then given back
    assert not any(hook.learning[40 : 40 + held]) and all(hook.learning[40 + held : 40 + held + 5])
    assert s.controller.learning
    assert any(f"learning held for {held} steps for the save" == e for _, e in s.events)


def test_saves_asked_in_a_burst_are_coalesced_into_one_more(tmp_path):
    """Five requests in one step and three while the first is copied: the first save, then one more."""
    s, r, hook = _run(tmp_path, "vasan2017/lfd", 4096, {30: 5, 35: 1, 40: 2}, 4.0)  # the loop copies 48 steps
    sv = r.summary["saves"]
    assert sv["requests"] == 8 and sv["started"] == 2 and sv["coalesced"] == 7 and sv["written"] == 2, sv
    assert len(hook.files) == 2


def test_a_pause_asked_while_learning_is_held_is_kept_after_the_copy(tmp_path):
    cfg = load_live_config(
        {**QUIET, "preset": "vasan2017/lfd", "duration": 2.0, "input": {"kind": "simulated", "speed": 4.0},
         "save": str(tmp_path / "ck.npz")}
    )  # fmt: skip

    class Pause(Hook):
        n = 0

        def step(self, t, values):
            self.n += 1

        def poll(self):
            return {20: [Command("save", None)], 22: [Command("pause", None)]}.get(self.n, [])

    s = build_session(cfg, hooks=[Pause()], echo=lambda *_: None)
    s.save_bytes_per_step, s.save_direct = 4096, False  # the loop copies: held for 48 steps
    r = s.run()
    assert r.ok and r.summary["saves"]["held_steps"] > 2 and not s.controller.learning


@pytest.mark.parametrize("direct", [True, False], ids=["the writer reads", "the loop copies"])
def test_a_write_that_fails_is_said_and_the_next_save_still_works(tmp_path, direct):
    """The checkpoint's folder gone: the writer's failure is an event (nothing raised into the loop), learning is
    given back; with the folder back, the next request is written."""
    import time

    from myolearn.runtime.saver import Saver

    s = build_session(load_live_config({**QUIET, "preset": "vasan2017/lfd"}), echo=lambda *_: None)
    folder = tmp_path / "ck"
    folder.mkdir()
    said: list[str] = []
    sv = Saver(s.controller.learners, s.controller, folder / "a.npz", event=said.append, direct=direct).open()
    try:
        for attempt in range(2):
            if attempt == 0:
                folder.rmdir()
            else:
                folder.mkdir()
            assert sv.request(float(attempt)) == "started" and not s.controller.learning
            deadline = time.monotonic() + 60
            while sv.busy and time.monotonic() < deadline:  # the loop's steps, bounded
                sv.step(float(attempt))
                time.sleep(0.001)
            assert not sv.busy and s.controller.learning
        assert sv.counts["failed"] == 1 and sv.counts["written"] == 1
        assert any(e.startswith("checkpoint NOT saved (FileNotFoundError") for e in said), said
        assert said[-1] == f"checkpoint saved: {folder / 'a.npz'}" and (folder / "a.npz").is_file()
    finally:
        sv.close()


def test_a_writer_that_does_not_start_leaves_the_session_running_and_its_saves_refused(tmp_path, monkeypatch):
    """The writer cannot start (here: its interpreter exits at once): the session says so and runs; the
    console's saves are refused (counted), and the checkpoint at the end is still written."""
    monkeypatch.setattr(sys, "executable", "/bin/false")  # (the helper-process kit starts the writer with it)
    said: list[str] = []
    cfg = load_live_config(
        {**QUIET, "preset": "vasan2017/lfd", "duration": 0.5, "input": {"kind": "simulated", "speed": 4.0},
         "save": str(tmp_path / "ck.npz")}
    )  # fmt: skip

    class Save(Hook):
        n = 0

        def step(self, t, values):
            self.n += 1

        def poll(self):
            return [Command("save", None)] if self.n == 10 else []

    s = build_session(cfg, hooks=[Save()], echo=said.append)
    r = s.run()
    assert r.ok and any("the checkpoint writer did not start" in e for e in said), said
    assert r.summary["commands"]["refused"] == 1 and "saves" not in r.summary
    assert any(e.startswith("refused save: no checkpoint writer") for _, e in s.events)
    assert load_learners(tmp_path / "ck.npz")["predictions"].steps.item() > 0
