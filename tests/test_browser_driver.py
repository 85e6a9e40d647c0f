"""`benchmarks/browser.py`: a headless Chromium driven over the DevTools protocol's pipe.

Each test starts a browser of its own and the pages it opens are served by a server of its
own (a thread, 127.0.0.1, a free port), so that the tests share nothing under xdist.
"""

from __future__ import annotations

import functools
import http.server
import re
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

from benchmarks.browser import Browser, BrowserError, chromium

pytestmark = pytest.mark.skipif(
    chromium() is None, reason="no chromium on PATH: the browser tests need Debian's chromium"
)

# A page's head: an empty icon of its own, or the browser asks the server for
# /favicon.ico and its 404 is a problem (see `benchmarks/browser.py`).
HEAD = '<!doctype html><meta charset="utf-8"><link rel="icon" href="data:,">'

Serve = Callable[[str, str], str]


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: object) -> None:
        pass


@pytest.fixture
def serve(tmp_path: Path) -> Iterator[Serve]:
    """`serve(name, html)` writes a page into a folder that a server of the test's own
    serves, and gives the page's URL."""
    handler = functools.partial(_QuietHandler, directory=str(tmp_path))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()

    def page(name: str, html: str) -> str:
        (tmp_path / name).write_text(html)
        return f"http://127.0.0.1:{server.server_address[1]}/{name}"

    try:
        yield page
    finally:
        server.shutdown()
        server.server_close()
        thread.join()


@pytest.fixture
def browser() -> Iterator[Browser]:
    with Browser(320, 240, timeout=10) as browser:
        yield browser


def until(condition: Callable[[], bool], what: str, timeout: float = 5.0) -> None:
    """Wait for something that the browser reports on its own time (its events)."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"no {what} within {timeout} s")
        time.sleep(0.02)


def test_a_webgl_canvas_cleared_to_red_is_red_in_the_screenshot_without_problems(
    browser: Browser, serve: Serve
) -> None:
    url = serve(
        "red.html",
        HEAD + '<body style="margin: 0"><canvas id="c" width="200" height="100"></canvas><script>'
        "const gl = document.getElementById('c').getContext('webgl');"
        "gl.clearColor(1, 0, 0, 1); gl.clear(gl.COLOR_BUFFER_BIT);"
        "window.renderer = gl.getParameter(gl.RENDERER);"
        "</script>",
    )
    browser.open(url)
    assert browser.evaluate("window.renderer")  # a WebGL context, not a null
    pixels = browser.screenshot()
    assert pixels.shape == (240, 320, 3) and pixels.dtype == np.uint8
    assert (pixels[:100, :200] == (255, 0, 0)).all()
    assert (pixels[100:, :] == 255).all() and (pixels[:, 200:] == 255).all()
    assert browser.problems == []


def test_a_console_error_and_an_uncaught_exception_are_problems(
    browser: Browser, serve: Serve
) -> None:
    browser.open(serve("error.html", HEAD + '\n<script>console.error("boom");</script>'))
    browser.open(serve("throw.html", HEAD + '\n<script>throw new Error("kaboom");</script>'))
    until(lambda: len(browser.problems) >= 2, "two problems")
    error, thrown = browser.problems
    assert re.fullmatch(
        r"console\.error: boom \(http://127\.0\.0\.1:\d+/error\.html:2:\d+\)", error
    )
    assert re.fullmatch(
        r"uncaught exception: Error: kaboom \(http://127\.0\.0\.1:\d+/throw\.html:2:\d+\)", thrown
    )


def test_a_page_without_an_icon_reports_the_favicon_that_the_server_has_not(
    browser: Browser, serve: Serve
) -> None:
    browser.open(serve("plain.html", "<!doctype html><p>no icon named"))
    until(lambda: bool(browser.problems), "problem")
    (problem,) = browser.problems
    assert problem.startswith("network error: Failed to load resource:") and "404" in problem
    assert problem.endswith("/favicon.ico)")


def test_evaluate_returns_numbers_lists_and_dicts_as_python(browser: Browser) -> None:
    assert browser.evaluate("6 * 7") == 42
    assert browser.evaluate("0.5 + 0.25") == 0.75
    assert browser.evaluate("[1, 'two', [3], null]") == [1, "two", [3], None]
    assert browser.evaluate("({a: 1, b: {c: [true]}})") == {"a": 1, "b": {"c": [True]}}
    assert browser.evaluate("undefined") is None
    assert browser.evaluate("new Promise(r => setTimeout(() => r('later'), 10))", True) == "later"


def test_an_expression_that_throws_raises_an_assertion_error_naming_the_error(
    browser: Browser,
) -> None:
    with pytest.raises(AssertionError, match="ReferenceError: nowhere is not defined"):
        browser.evaluate("nowhere + 1")
    with pytest.raises(AssertionError, match="Error: refused"):
        browser.evaluate("Promise.reject(new Error('refused'))", await_promise=True)
    assert browser.problems == []  # an evaluation's exception is the caller's, not the page's


def test_wait_for_gives_the_first_truthy_value(browser: Browser) -> None:
    browser.evaluate("setTimeout(() => { window.ready = {frames: 3}; }, 100)")
    assert browser.wait_for("window.ready", timeout=5) == {"frames": 3}


def test_wait_for_times_out_naming_the_expression_and_its_last_value(browser: Browser) -> None:
    with pytest.raises(TimeoutError, match=r"'document.title' was not true within 0.3 s.*''"):
        browser.wait_for("document.title", timeout=0.3)


def test_a_browser_that_ends_at_its_start_says_so_with_its_stderr(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    fake = tmp_path / "chromium"
    fake.write_text('#!/bin/sh\necho "no display for you" >&2\nexit 3\n')
    fake.chmod(0o755)
    monkeypatch.setattr("benchmarks.browser.chromium", lambda: str(fake))
    with pytest.raises(BrowserError, match=r"exited with status 3(.|\n)*no display for you"):
        Browser(timeout=5)


def test_closing_twice_is_harmless_and_a_closed_browser_refuses_commands() -> None:
    browser = Browser(timeout=10)
    browser.close()
    browser.close()
    with pytest.raises(BrowserError, match="closed"):
        browser.evaluate("1")


def test_a_crashed_page_is_a_problem_and_refuses_commands_at_once(browser: Browser) -> None:
    with pytest.raises(BrowserError, match="the page crashed"):
        browser.send("Page.crash")
    assert browser.problems == ["the page crashed"]
    with pytest.raises(BrowserError, match=r"the page crashed: no Runtime\.evaluate"):
        browser.evaluate("1")
