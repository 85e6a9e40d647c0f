"""`view --web` (`sim.outputs.web.live`): loopback only, one URL with a token, frames of
the physics as events, pause and restart, and nothing left listening once it ends."""

from __future__ import annotations

import http.client
import json
import os
import signal
import socket
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import pytest

from sim.cli import main

ROOT = Path(__file__).resolve().parent.parent


@dataclass
class Served:
    """A running `view --web` and what it printed first."""

    process: subprocess.Popen[str]
    url: str
    port: int
    token: str

    def request(
        self, method: str, path: str, cookie: str | None = None, body: Any = None
    ) -> http.client.HTTPResponse:
        connection = http.client.HTTPConnection("127.0.0.1", self.port, timeout=30)
        headers = {} if cookie is None else {"Cookie": cookie}
        data = None if body is None else json.dumps(body)
        if data is not None:
            headers["Content-Type"] = "application/json"
        connection.request(method, path, body=data, headers=headers)
        return connection.getresponse()

    def cookie(self) -> str:
        """The cookie the tokened URL sets."""
        response = self.request("GET", urlsplit(self.url).path + "?" + urlsplit(self.url).query)
        assert response.status == 303 and response.getheader("Location") == "/?live=1"
        return response.getheader("Set-Cookie", "").split(";")[0]


@contextmanager
def served(*args: str, env: dict[str, str] | None = None) -> Iterator[Served]:
    """`python -m sim view scenario2 --web --port 0 ARGS` until the block ends (SIGTERM
    if it runs yet), in the environment `env` (this one's where None)."""
    process = subprocess.Popen(
        [sys.executable, "-m", "sim", "view", "scenario2", "--web", "--port", "0", *args],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert process.stdout is not None
        line = process.stdout.readline()
        assert line.startswith("open http://127.0.0.1:"), (line, process.stderr.read())
        url = line.split()[1]
        parts = urlsplit(url)
        yield Served(process, url, int(parts.port or 0), parts.query.split("token=")[1])
    finally:
        if process.poll() is None:
            process.send_signal(signal.SIGTERM)
        process.wait(30)


def frames(served: Served, cookie: str, count: int) -> list[dict[str, Any]]:
    """The next `count` frames of `events`."""
    response = served.request("GET", "/events", cookie)
    assert response.status == 200
    assert response.getheader("Content-Type") == "text/event-stream"
    got = []
    while len(got) < count:
        line = response.readline().decode()
        if line.startswith("data: "):
            got.append(json.loads(line[6:]))
    response.close()
    return got


def frame_where(served: Served, cookie: str, state: str) -> dict[str, Any]:
    """The first frame of `events` in `state` (the latest frame comes first)."""
    response = served.request("GET", "/events", cookie)
    for _ in range(1000):  # lines: a comment every 0.5 s without frames
        line = response.readline().decode()
        if line.startswith("data: ") and (frame := json.loads(line[6:]))["state"] == state:
            response.close()
            return frame
    raise AssertionError(f"no {state} frame")


def test_it_prints_one_loopback_url_and_refuses_requests_without_its_token() -> None:
    with served("--t-final", "2") as s:
        assert len(s.token) >= 32
        for path in ("/", "/viewer.js", "/scene.json", "/events", "/?token=wrong"):
            assert s.request("GET", path).status == 403, path
        assert s.request("POST", "/control", body={"action": "pause"}).status == 403
        cookie = s.cookie()
        page = s.request("GET", "/", cookie)
        assert page.status == 200 and b"viewer.js" in page.read()
        scene = json.loads(s.request("GET", "/scene.json", cookie).read())
        assert scene["title"] == "scenario2" and scene["frames"] is None
        names = [scene["geoms"][i]["name"] for i in scene["moving"]]
        assert "link2_visual" in names and "ghost_link1" in names


def test_events_are_the_runs_frames_and_pause_play_and_restart_act_on_it() -> None:
    with served("--t-final", "10") as s:
        cookie = s.cookie()
        first = frames(s, cookie, 3)
        assert [f["state"] for f in first] == ["running"] * 3
        assert first[0]["t"] < first[1]["t"] < first[2]["t"]
        assert len(first[0]["pose"]) == 7 * len(
            json.loads(s.request("GET", "/scene.json", cookie).read())["moving"]
        )
        assert s.request("POST", "/control", cookie, {"action": "pause"}).status == 204
        paused = frame_where(s, cookie, "paused")
        assert frames(s, cookie, 1)[0]["t"] == paused["t"]  # no step while paused
        assert s.request("POST", "/control", cookie, {"action": "speed", "value": 4}).status == 204
        assert s.request("POST", "/control", cookie, {"action": "play"}).status == 204
        later = frames(s, cookie, 2)
        assert later[-1]["t"] > paused["t"] and later[-1]["speed"] == 4
        assert s.request("POST", "/control", cookie, {"action": "restart"}).status == 204
        again = frames(s, cookie, 2)
        assert any(f["restarted"] for f in again) or again[0]["t"] < later[-1]["t"]
        bad = s.request("POST", "/control", cookie, {"action": "speed", "value": -1})
        assert bad.status == 400 and b"speed must be" in bad.read()


@pytest.mark.parametrize("ending", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_a_signal_ends_it_and_nothing_is_left_listening(ending: signal.Signals) -> None:
    with served("--t-final", "4") as s:
        cookie = s.cookie()
        frames(s, cookie, 1)
        s.process.send_signal(ending)
        assert s.process.wait(30) == 128 + ending
        assert s.process.stderr is not None
        err = s.process.stderr.read()
        assert "Traceback" not in err and err.strip().endswith("interrupted")
        with pytest.raises(ConnectionRefusedError):
            socket.create_connection(("127.0.0.1", s.port), timeout=5)


def test_a_port_in_use_is_one_line_and_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        assert main(["view", "scenario2", "--web", "--port", str(port)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"port {port} on 127.0.0.1 is in use" in err


@pytest.mark.parametrize(
    ("host", "says"),
    [("192.0.2.1", "cannot listen on 192.0.2.1"), ("no-such-host.invalid", "cannot resolve")],
)
def test_a_host_that_cannot_be_bound_is_one_line_and_exit_2(
    capsys: pytest.CaptureFixture[str], host: str, says: str
) -> None:
    assert main(["view", "scenario2", "--web", "--host", host, "--port", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and says in err


def test_host_and_port_without_web_are_refused(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["view", "scenario2", "--port", "9000"]) == 2
    assert "--web" in capsys.readouterr().err


# Run in a process of its own: a worker of the suite may hold listeners of other tests.
SOCKETS = """
import socket
from sim.errors import ServeError
from sim.outputs.web.live import open_server
from sim.outputs.web.sockets import check_listening, listening

one, two = socket.socket(), socket.socket(socket.AF_INET6)
one.bind(("127.0.0.1", 0)); two.bind(("::1", 0)); one.listen(); two.listen()
found = listening()
print("both", ("127.0.0.1", one.getsockname()[1]) in found, ("::1", two.getsockname()[1]) in found)
two.close()
try:
    open_server("127.0.0.1", 0)
except ServeError as err:
    left = listening() == [("127.0.0.1", one.getsockname()[1])]
    print("refused", "refusing to serve" in str(err), left)
one.close()
server = open_server("127.0.0.1", 0)
check_listening("127.0.0.1", server.server_address[1])
try:
    check_listening("0.0.0.0", server.server_address[1])
except ServeError as err:
    print("elsewhere", "asked to listen on 0.0.0.0" in str(err))
server.server_close()
print("closed", listening() == [])
"""


def test_the_server_refuses_to_serve_when_the_process_listens_anywhere_else() -> None:
    """What an upgrade of whatever serves could do (a second socket, another address):
    the kernel lists every socket of the process, IPv4 and IPv6; another listener makes
    `open_server` refuse and close its own; a server on 127.0.0.1 is not one on 0.0.0.0."""
    done = subprocess.run(
        [sys.executable, "-c", SOCKETS], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split("\n")[:-1] == [
        "both True True",
        "refused True True",
        "elsewhere True",
        "closed True",
    ]


def test_it_serves_on_a_machine_without_a_display() -> None:
    """No DISPLAY or WAYLAND_DISPLAY: the URL is printed and the page is served."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    with served("--t-final", "2", env=env) as s:
        assert s.request("GET", "/", s.cookie()).status == 200
