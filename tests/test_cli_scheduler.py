"""An address that is not a Dask scheduler (nothing there, an HTTP
server, a server answering HTTP 426, one that never answers or hangs up) is one line and
exit code 2 within the scheduler timeout, cut short here; nothing is written. And a
LocalCluster started for the command writes the local pool's map, and beside another
cluster says nothing.

The servers listen on the loopback address only, in threads of the test.
"""

from __future__ import annotations

import http.server
import socket
import socketserver
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

import sim.studies.parallel
from sim.cli import main
from sim.folders import MODELS_DIR


class _Http(http.server.BaseHTTPRequestHandler):
    def do_GET(self) -> None:
        self.send_response(200)
        self.end_headers()

    def log_message(self, *_args: object) -> None:  # its lines would be the command's stderr
        pass


def _answering(reply: bytes) -> type[socketserver.BaseRequestHandler]:
    class Handler(socketserver.BaseRequestHandler):
        def handle(self) -> None:
            self.request.recv(65536)
            self.request.sendall(reply)

    return Handler


class _Server(socketserver.ThreadingTCPServer):
    daemon_threads = True

    def __init__(self, handler: type[socketserver.BaseRequestHandler]) -> None:
        super().__init__(("127.0.0.1", 0), handler)
        self.done = threading.Event()  # the test is over: a silent handler may end


class _Silent(socketserver.BaseRequestHandler):
    server: _Server

    def handle(self) -> None:
        self.request.recv(65536)
        self.server.done.wait(10)


def _closed_port() -> int:
    """A loopback port nobody listens on (bound a moment by this test, then freed)."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


HANDLERS: dict[str, type[socketserver.BaseRequestHandler] | None] = {
    "nothing listening": None,
    "an HTTP server": _Http,
    "a server answering HTTP 426": _answering(
        b"HTTP/1.1 426 Upgrade Required\r\nContent-Length: 0\r\n\r\n" * 4
    ),
    "a server that never answers": _Silent,
    "a server that hangs up at once": _answering(b""),
}


@pytest.fixture
def address(request: pytest.FixtureRequest) -> Iterator[str]:
    handler = HANDLERS[request.param]
    if handler is None:
        yield f"tcp://127.0.0.1:{_closed_port()}"
        return
    server = _Server(handler)
    threading.Thread(target=server.serve_forever, args=(0.05,), daemon=True).start()
    try:
        yield f"tcp://127.0.0.1:{server.server_address[1]}"
    finally:
        server.done.set()
        server.shutdown()
        server.server_close()


STRESS = ["stress", "scenario1", "--axis", "mass_scale", "--values", "1.1", "--t-final", "0.1"]


@pytest.mark.parametrize("address", list(HANDLERS), indirect=True)
def test_an_address_that_is_not_a_dask_scheduler_is_one_line_and_exit_2(
    address: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.setattr(sim.studies.parallel, "SCHEDULER_TIMEOUT", 0.5)
    (tmp_path / "kept.json").write_text("{}")
    code = main([*STRESS, "--scheduler", address, "--out", str(tmp_path), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith(f"error: cannot reach the Dask scheduler at {address}: "), err
    assert [p.name for p in tmp_path.iterdir()] == ["kept.json"]
    assert (tmp_path / "kept.json").read_text() == "{}"


def test_a_local_cluster_writes_the_pools_map_and_beside_another_says_nothing_of_its_port(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """`--scheduler local` (a LocalCluster started for the command, here of one worker
    process) writes the physics map of the local pool, byte for byte: the crate example,
    a box that drops and turns, whose compiled rows each process calls at its own
    addresses (`controller.obstacles.kind.addresses`). Dask's scheduler
    serves HTTP (health, metrics) on 8787 unless told otherwise, and warns on stderr when
    another cluster holds that port: here a socket of the test, and stderr stays empty."""
    import matplotlib.pyplot as plt

    monkeypatch.setattr("sim.outputs.figure.save_figure", lambda fig, _path: plt.close(fig))
    crate = str(MODELS_DIR / "examples" / "scenario2-crate.toml")
    argv = ["sweep", crate, "--mode", "dynamic", "--grid", "4", "--t-final", "0.5"]
    pool, cluster = tmp_path / "pool", tmp_path / "cluster"
    pool.mkdir()
    cluster.mkdir()
    assert main([*argv, "--workers", "2", "--out", str(pool)]) == 0
    with socket.socket() as taken:
        try:
            taken.bind(("127.0.0.1", 8787))
            taken.listen()
        except OSError:  # held already, as the test wants
            pass
        local = ["--scheduler", "local", "--workers", "1", "--out", str(cluster)]
        result = subprocess.run(
            [sys.executable, "-m", "sim", *argv, *local], capture_output=True, text=True
        )
    assert (result.returncode, result.stderr) == (0, "")
    name = "scenario2-crate-paper-lyapunov-physics-grid4-t0.5s.json"
    assert (cluster / name).read_bytes() == (pool / name).read_bytes()
