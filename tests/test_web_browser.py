"""The browser viewer in a real browser (headless Chromium, `benchmarks/browser.py`): a replay
of a committed demo run as the documentation site serves it, and `view --web` live.

Each page must load without a problem (no console error or warning, no uncaught
exception, no failed request), draw a scene that is not blank, move the arm while it
plays, and (the replay) show on the slider's time the frame of that time.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_web_live import served

from benchmarks.browser import Browser, chromium
from benchmarks.viewer import static_site

ROOT = Path(__file__).resolve().parent.parent
DOCUMENT = ROOT / "renders" / "scenario2-paper-lyapunov-replay.json"
BACKGROUND = 0xF4  # the page's grey, each channel

pytestmark = pytest.mark.skipif(
    chromium() is None, reason="no chromium on PATH: the browser tests need Debian's chromium"
)


@pytest.fixture
def site() -> Iterator[str]:
    """The committed Scenario 2 replay as the documentation site serves it
    (`benchmarks.viewer.static_site`); the replay page's URL."""
    with static_site([DOCUMENT]) as root:
        yield f"{root}/replay/viewer.html?data=../renders/{DOCUMENT.name}"


# The panels (readout, controls) hidden: what a screenshot shows is the scene alone.
SCENE_ONLY = "document.querySelectorAll('.panel').forEach(p => p.style.visibility = 'hidden')"


def scene(browser: Browser) -> np.ndarray:
    """A screenshot of the scene alone, the panels hidden for it."""
    browser.evaluate(SCENE_ONLY)
    image = browser.screenshot()
    browser.evaluate("document.querySelectorAll('.panel').forEach(p => p.style.visibility = '')")
    return image


def drawn(image: np.ndarray) -> float:
    """The share of pixels that are not the page's background (a blank canvas is 0)."""
    return float(np.mean(np.any(image != BACKGROUND, axis=2)))


def differ(a: np.ndarray, b: np.ndarray) -> float:
    """The share of pixels that changed between two screenshots."""
    return float(np.mean(np.any(np.abs(a.astype(int) - b.astype(int)) > 8, axis=2)))


def test_a_replay_loads_clean_draws_the_room_and_moves_the_arm_while_playing(site: str) -> None:
    with Browser(800, 600) as browser:
        browser.open(site)
        browser.wait_for("window.viewer && window.viewer.ready")
        assert browser.evaluate("window.viewer.mode") == "replay"
        assert drawn(scene(browser)) > 0.2  # the backdrop, the walls, the arm
        browser.evaluate("window.viewer.seek(0.5); window.viewer.play()")
        first, t0 = scene(browser), browser.evaluate("window.viewer.time()")
        time.sleep(1.0)
        second, t1 = scene(browser), browser.evaluate("window.viewer.time()")
        assert browser.evaluate("window.viewer.playing()")
        assert t1 - t0 > 0.3  # played on, at 1x, however slow the machine draws
        assert differ(first, second) > 0.001  # the arm (and its trail) moved on screen
        assert browser.problems == []


def test_the_slider_shows_the_frame_of_the_time_it_names(site: str) -> None:
    """Moving the slider to t puts the frame nearest t on the page: its time, the
    end-effector and link 2's pose are the document's at that frame."""
    document: dict[str, Any] = json.loads(DOCUMENT.read_text())
    frames = document["frames"]
    t = np.array(frames["t"])
    moving = [document["geoms"][i]["name"] for i in document["moving"]]
    link2 = moving.index("link2_visual")
    with Browser(800, 600) as browser:
        browser.open(site)
        browser.wait_for("window.viewer && window.viewer.ready")
        shots = []
        for when in (1.0, 6.3):
            browser.evaluate(
                "(() => { const s = document.querySelector('input[type=range]');"
                f" s.value = {when}; s.dispatchEvent(new Event('input')); }})()"
            )
            i = int(np.argmin(np.abs(t - when)))
            assert browser.evaluate("window.viewer.frame()") == i
            assert browser.evaluate("window.viewer.time()") == pytest.approx(t[i])
            assert browser.evaluate("window.viewer.hand()") == pytest.approx(frames["ee"][i])
            pose = frames["poses"][i][7 * link2 : 7 * link2 + 7]
            assert browser.evaluate(f"window.viewer.pose({link2})") == pytest.approx(pose)
            shots.append(scene(browser))
        assert differ(*shots) > 0.001
        assert browser.problems == []


def test_the_live_view_streams_the_physics_to_a_browser() -> None:
    """`view scenario2 --web`: the printed URL opens the live page (its token becomes a
    cookie), which draws the scene, begins the run again on its restart button and moves
    the arm a second later. The run restarted, not the one the server began: a browser
    that took seconds to start on a loaded machine would join that one with the arm at
    rest, or after its end, when one frame, the last, is all there is to receive."""
    with served("--t-final", "6") as s, Browser(800, 600) as browser:
        browser.open(s.url)
        browser.wait_for("window.viewer && window.viewer.ready")
        assert browser.evaluate("window.viewer.mode") == "live"
        assert drawn(scene(browser)) > 0.2
        browser.evaluate("document.getElementById('restart').click()")
        browser.wait_for("window.viewer.restarts() === 1 && window.viewer.time() > 0.2")
        first, t0 = scene(browser), browser.evaluate("window.viewer.time()")
        time.sleep(1.0)
        second, t1 = scene(browser), browser.evaluate("window.viewer.time()")
        assert t1 > t0 and differ(first, second) > 0.001
        assert browser.problems == []
