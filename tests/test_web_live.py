"""`view --web` (`sim.outputs.web.live`): loopback only, one URL with a token, frames of
the physics as events, pause and restart, and nothing left listening once it ends."""

from __future__ import annotations

import http.client
import json
import os
import select
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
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
        if not line.startswith("open "):
            process.kill()
            raise AssertionError(f"{line!r}, {process.communicate()[1]}")
        assert line.startswith("open http://127.0.0.1:"), line
        url = line.split()[1]
        parts = urlsplit(url)
        yield Served(process, url, int(parts.port or 0), parts.query.split("token=")[1])
    finally:
        if process.poll() is None:
            process.send_signal(signal.SIGTERM)
        process.wait(30)


class Events:
    """One browser's `events` stream, read a frame at a time."""

    LINES = 2000  # read at most, each frame or a comment every 0.5 s: a hang is a failure

    def __init__(self, served: Served, cookie: str) -> None:
        self.response = served.request("GET", "/events", cookie)
        assert self.response.status == 200
        assert self.response.getheader("Content-Type") == "text/event-stream"

    def next(self, where: Callable[[dict[str, Any]], bool] = lambda _: True) -> dict[str, Any]:
        """The next frame for which `where` holds."""
        for _ in range(self.LINES):
            line = self.response.readline().decode()
            if line.startswith("data: ") and where(frame := json.loads(line[6:])):
                return frame
        raise AssertionError("no such frame")

    def close(self) -> None:
        self.response.close()


def latest(served: Served, cookie: str) -> dict[str, Any]:
    """The latest frame, what a browser connecting now gets first."""
    events = Events(served, cookie)
    try:
        return events.next()
    finally:
        events.close()


def test_it_prints_one_loopback_url_and_refuses_requests_without_its_token() -> None:
    """On a machine without a display (no DISPLAY, no WAYLAND_DISPLAY): only requests
    with the URL's token, then its cookie, are answered."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    with served("--t-final", "2", env=env) as s:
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
        events = Events(s, cookie)
        first = [events.next() for _ in range(3)]
        assert [f["state"] for f in first] == ["running"] * 3
        assert first[0]["t"] < first[1]["t"] < first[2]["t"]
        moving = json.loads(s.request("GET", "/scene.json", cookie).read())["moving"]
        assert len(first[0]["pose"]) == 7 * len(moving)
        assert s.request("POST", "/control", cookie, {"action": "pause"}).status == 204
        paused = events.next(lambda f: f["state"] == "paused")
        time.sleep(0.5)
        assert latest(s, cookie)["t"] == paused["t"]  # no step while paused
        assert s.request("POST", "/control", cookie, {"action": "speed", "value": 4}).status == 204
        assert s.request("POST", "/control", cookie, {"action": "play"}).status == 204
        later = events.next(lambda f: f["t"] > paused["t"])  # it steps again
        assert later["state"] == "running" and later["speed"] == 4
        gone = events.next(lambda f: f["t"] > 2.0)  # 0.5 s at 4x
        assert s.request("POST", "/control", cookie, {"action": "speed", "value": 1}).status == 204
        assert s.request("POST", "/control", cookie, {"action": "restart"}).status == 204
        # The first frame of the new run this browser gets (the latest when it looks),
        # early in it at 1x: the run began again from t = 0.
        again = events.next(lambda f: f["restarted"])
        assert again["t"] < gone["t"] and again["state"] == "running"
        events.close()
        for bad, says in (
            ({"action": "speed", "value": -1}, b"speed must be"),
            ({"action": "fly"}, b"action must be one of"),
            ([1, 2], b"a control is a JSON object"),
        ):
            answer = s.request("POST", "/control", cookie, bad)
            assert answer.status == 400 and says in answer.read()


def test_a_cookie_of_another_server_of_127_0_0_1_does_not_lock_the_page_out() -> None:
    """Browsers send every cookie of the host, whatever the port: one the standard
    library's parser cannot read, ahead of this server's, is passed over."""
    with served("--t-final", "2") as s:
        cookie = s.cookie()
        for other in ('json={"a":1}', "x=a b", 'other="a"b"'):
            assert s.request("GET", "/scene.json", f"{other}; {cookie}").status == 200
        assert s.request("GET", "/?token=%C3%A9").status == 403
        assert s.request("GET", "/scene.json", "lyapunov_arm_1=\u00e9").status == 403


def test_a_browser_that_goes_away_is_one_line_and_the_run_goes_on() -> None:
    with served("--t-final", "10") as s:
        cookie = s.cookie()
        events = Events(s, cookie)
        events.next()
        events.close()
        assert s.process.stdout is not None
        ready, _, _ = select.select([s.process.stdout], [], [], 30)
        assert ready, "nothing said within 30 s"
        assert s.process.stdout.readline() == "a browser disconnected (127.0.0.1)\n"
        assert latest(s, cookie)["state"] == "running"


@pytest.mark.parametrize("ending", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_a_signal_ends_it_at_once_in_one_line_while_a_browser_connects(
    ending: signal.Signals,
) -> None:
    """The signal right after the URL, as the physics starts and a browser connects:
    exit code 128 + the signal's number, "interrupted", no traceback, no crash."""
    with served("--t-final", "4") as s:
        events = Events(s, s.cookie())
        s.process.send_signal(ending)
        assert s.process.wait(30) == 128 + ending
        assert s.process.stderr is not None
        err = s.process.stderr.read()
        assert "Traceback" not in err and "Fatal" not in err
        assert err.strip().endswith("interrupted")
        events.close()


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
