"""The console on a real ``myolearn live`` run: a key press and a button click reach the learner, as recorded.

Chromium (Playwright) opens the URL the CLI prints for a ``pilarski2011/human``
session with recording on, presses ``+`` on the keyboard and clicks the
page's ``-`` button, then stops the run with the page's stop button. The
recording must hold the two presses on ``/reward/presses`` as ``+0.5`` and
``-0.5``, and the reward the learner was given (``/reward/reward``) must be
the paper's trace of them: 0.5 in the step of the press, then 0.01 of it in
the next, then zero (below the 1e-3 threshold). Skipped where Chromium or
Playwright is missing unless MYOLEARN_REQUIRE_BROWSER=1.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest_console import Live, missing
from myolearn.bench.console import CHROMIUM, CHROMIUM_ARGS
from myolearn.io.rosbag import Playback

pytestmark = pytest.mark.slow


def test_a_key_and_a_button_reach_the_learner_as_recorded(tmp_path):
    if not CHROMIUM.exists():
        missing(f"{CHROMIUM} is missing (apt-get install chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        missing("playwright is not installed (pip install playwright)")
    cfg = {
        "preset": "pilarski2011/human",
        "duration": 600.0,
        "loop": {"watchdog_periods": 1e6},
        "record": {"path": str(tmp_path / "rec")},
    }
    (tmp_path / "live.json").write_text(json.dumps(cfg))
    live = Live(tmp_path / "live.json")
    try:
        url = live.wait_url(300)
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            page = browser.new_page()
            assert page.goto(url).status == 200
            page.wait_for_function("() => window.__console && window.__console.renders > 3", timeout=120_000)
            page.keyboard.press("+")
            page.wait_for_function("() => document.getElementById('count-plus').textContent === '1'", timeout=60_000)
            page.click("#minus")
            page.wait_for_function("() => document.getElementById('count-minus').textContent === '1'", timeout=60_000)
            page.click("#stop")
            page.wait_for_selector("#banner", state="visible", timeout=120_000)
            banner = page.text_content("#banner-title")
            browser.close()
        summary = live.summary(120)
    finally:
        live.kill()
    assert banner == "Run stopped: stop" and summary["stopped_by"] == "stop"
    assert summary["presses"] == 2

    tracks = Playback(tmp_path / "rec", topics=["/reward/presses", "/reward/reward"]).load()
    presses = tracks["/reward/presses"].events()
    assert [text for _, text in presses] == ["+0.5", "-0.5"]
    rew = tracks["/reward/reward"]
    for ns, text in presses:
        k = int(np.searchsorted(rew.ns, ns))
        assert rew.ns[k] == ns  # the press is stamped with the step that gave it to the learner
        r = float(text)
        assert rew.values[k, 0] == r and rew.values[k + 1, 0] == pytest.approx(0.01 * r, rel=1e-12)
        assert rew.values[k + 2, 0] == 0.0  # 1e-4 * 0.5 is below the trace's threshold
    assert np.count_nonzero(rew.values[:, 0]) == 4
