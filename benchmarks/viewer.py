"""The browser viewer's cost: its page's weight, and its start-up in headless Chromium
(`benchmarks.browser`), for a replay as the documentation site serves it, as one file,
and live (`view --web`).

Start-up is from the browser being asked to open the page to its first frame drawn
(`window.viewer.ready`), fastest of `repeats`, each in a fresh browser; a live view's
server is started once beforehand (its own start, compiling included, is timed apart:
from the process's start to the URL it prints).
"""

from __future__ import annotations

import functools
import http.server
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from benchmarks.browser import Browser, chromium
from benchmarks.results import Machine
from sim.errors import BackendError
from sim.folders import RENDERS
from sim.outputs.web.page import STATIC, single_page

DOCUMENT = RENDERS / "scenario2-paper-lyapunov-replay.json"
READY = "window.viewer && window.viewer.ready"


@dataclass(frozen=True)
class ViewerBench:
    """The viewer's page weight and start-up.

    Attributes:
        asset_bytes: Each of the page's files (shared by every replay of a site).
        document_bytes: Each committed replay document (`make demo`).
        single_page_bytes: `render --html`'s page of the Scenario 2 document.
        repeats: Loads, of which each time is the fastest.
        replay_site_s: The site's replay page to its first frame [s].
        replay_file_s: The one-file page (file://) to its first frame [s].
        live_s: The live page to its first frame [s].
        live_server_s: `view --web` from its process's start to its URL [s].
        machine: Where it ran.
    """

    asset_bytes: dict[str, int]
    document_bytes: dict[str, int]
    single_page_bytes: int
    repeats: int
    replay_site_s: float
    replay_file_s: float
    live_s: float
    live_server_s: float
    machine: Machine


def bench_viewer(repeats: int = 5) -> ViewerBench:
    """Measure the page's weight and each start-up (module docstring).

    Raises:
        BackendError: No chromium on PATH.
    """
    if chromium() is None:
        raise BackendError("--viewer needs Debian's chromium on PATH (apt-get install chromium)")
    assets = {p.name: p.stat().st_size for p in sorted(STATIC.iterdir())}
    documents = {p.name: p.stat().st_size for p in sorted(RENDERS.glob("*-replay.json"))}
    single = single_page(DOCUMENT.read_text())
    with tempfile.TemporaryDirectory() as folder:
        page = Path(folder) / "scenario2.html"
        page.write_text(single)
        replay_file = _fastest(lambda: page.as_uri(), repeats)
    with static_site([DOCUMENT]) as root:
        site = f"{root}/replay/viewer.html?data=../renders/{DOCUMENT.name}"
        replay_site = _fastest(lambda: site, repeats)
    started = time.perf_counter()
    process = subprocess.Popen(
        [sys.executable, "-m", "sim", "view", "scenario2", "--web", "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,  # its "interrupted" when the benchmark ends it
        text=True,
    )
    try:
        assert process.stdout is not None
        url = process.stdout.readline().split()[1]
        live_server = time.perf_counter() - started
        live = _fastest(lambda: url, repeats)
    finally:
        process.send_signal(signal.SIGTERM)
        process.wait(30)
    return ViewerBench(
        assets,
        documents,
        len(single.encode()),
        repeats,
        replay_site,
        replay_file,
        live,
        live_server,
        Machine.now(),
    )


def _fastest(url: Callable[[], str], repeats: int) -> float:
    """The fastest of `repeats` opens of the page at `url()` to its first frame [s]."""
    best = float("inf")
    for _ in range(repeats):
        with Browser(800, 600) as browser:
            start = time.perf_counter()
            browser.open(url())
            browser.wait_for(READY, interval=0.005)
            best = min(best, time.perf_counter() - start)
            if browser.problems:
                raise RuntimeError(f"the page reported problems: {browser.problems}")
    return best


@contextmanager
def static_site(documents: Sequence[Path]) -> Iterator[str]:
    """The documentation site's layout of the replays (`docs/hooks.py`: the page under
    replay/, the documents under renders/) in a temporary folder, served by a static
    server on 127.0.0.1 on a thread; its root URL."""
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        shutil.copytree(STATIC, root / "replay")
        (root / "renders").mkdir()
        for document in documents:
            shutil.copy(document, root / "renders")
        handler = functools.partial(_Quiet, directory=folder)
        with http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler) as server:
            threading.Thread(target=server.serve_forever, daemon=True).start()
            try:
                yield f"http://127.0.0.1:{server.server_address[1]}"
            finally:
                server.shutdown()


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: object) -> None:
        """Quiet: a test or a benchmark says what it found."""


def print_viewer(r: ViewerBench) -> None:
    """The figures, one line each."""
    assets = sum(r.asset_bytes.values())
    parts = ", ".join(f"{name} {size}" for name, size in r.asset_bytes.items())
    print(f"the viewer's page: {assets} bytes ({parts}), shared by every replay of a site")
    for name, size in r.document_bytes.items():
        print(f"  {name}: {size} bytes; with the page {size + assets} bytes")
    print(f"render --html's one-file page of {DOCUMENT.name}: {r.single_page_bytes} bytes")
    print(
        f"to the first frame in headless Chromium (fastest of {r.repeats}; {r.machine.cpus} "
        f"CPUs, load {r.machine.load_1min}): the site's replay {r.replay_site_s:.3f} s, the "
        f"one-file page {r.replay_file_s:.3f} s, live {r.live_s:.3f} s; view --web's "
        f"server to its URL {r.live_server_s:.2f} s"
    )
