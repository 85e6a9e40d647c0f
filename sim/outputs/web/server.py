"""The live view's HTTP server (`sim.outputs.web.live`): one address, one token.

It serves only requests that carry the token: the URL it prints has it, and the page
it opens keeps it as a cookie for the rest (as Jupyter does), since any user of a
shared machine can reach 127.0.0.1. Once listening it asks the kernel which sockets
this process listens on (`sim.outputs.web.sockets`) and refuses to go on unless that one
is the only one. The page's buttons post to `control`; the frames go out as
server-sent events on `events`.
"""

from __future__ import annotations

import errno
import http.server
import json
import secrets
import socket
import sys
from collections.abc import Callable
from dataclasses import dataclass
from io import BufferedIOBase
from typing import Any
from urllib.parse import parse_qs, urlsplit

from sim.errors import ServeError
from sim.outputs.web.document import document_json
from sim.outputs.web.feed import ACTIONS, MAX_SPEED, Action, Controls, Feed
from sim.outputs.web.page import PAGE, SCRIPT, STYLE
from sim.outputs.web.sockets import check_listening

STATIC_FILES = {"/viewer.js": SCRIPT, "/viewer.css": STYLE}
TYPES = {".js": "text/javascript; charset=utf-8", ".css": "text/css; charset=utf-8"}
MAX_BODY = 1024  # [bytes] of a control request


@dataclass(frozen=True)
class Site:
    """What the server serves and to whom.

    Attributes:
        token: The secret the URL carries and the cookie keeps.
        cookie: The cookie's name (the port in it: servers on other ports keep theirs).
        document: The scene document without frames (`scene.json`).
        feed: The frames.
        controls: The run's controls.
        report: Prints one line for the user.
    """

    token: str
    cookie: str
    document: bytes
    feed: Feed
    controls: Controls
    report: Callable[[str], None]


class Handler(http.server.BaseHTTPRequestHandler):
    """One request: the page, its assets, the scene, the events, a control; 403 without
    the token, 404 for anything else."""

    server: LiveServer
    protocol_version = "HTTP/1.1"
    # [s] a connection may stay silent before it is closed: an idle or half-sent request
    # holds a thread no longer (the events stream writes every `WAIT`).
    timeout = 30.0

    def do_GET(self) -> None:
        site = self.server.site
        url = urlsplit(self.path)
        given = parse_qs(url.query).get("token", [""])[0]
        if url.path == "/" and _same(given, site.token):
            # The token leaves the address bar for the cookie (Jupyter's way).
            cookie = f"{site.cookie}={site.token}; Path=/; HttpOnly; SameSite=Strict"
            self._send(303, b"", "text/plain", {"Location": "/?live=1", "Set-Cookie": cookie})
            return
        if not self._authorised():
            return
        if url.path == "/":
            self._send(200, PAGE.read_bytes(), "text/html; charset=utf-8")
        elif url.path in STATIC_FILES:
            path = STATIC_FILES[url.path]
            self._send(200, path.read_bytes(), TYPES[path.suffix])
        elif url.path == "/scene.json":
            self._send(200, site.document, "application/json")
        elif url.path == "/events":
            self._events()
        else:
            self._send(404, b"not found\n", "text/plain")

    def do_POST(self) -> None:
        if not self._authorised():
            return
        if urlsplit(self.path).path != "/control":
            self._send(404, b"not found\n", "text/plain")
            return
        try:
            action, value = _control(self.headers.get("Content-Length", ""), self.rfile)
        except ValueError as err:
            self._send(400, f"{err}\n".encode(), "text/plain")
            return
        self.server.site.controls.apply(action, value)
        self._send(204, b"", "text/plain")

    def _authorised(self) -> bool:
        """Whether the request carries the cookie; a 403 if not."""
        site = self.server.site
        if _same(_cookie(self.headers.get("Cookie", ""), site.cookie), site.token):
            return True
        body = b"forbidden: open the URL with the token that lyapunov-arm view --web printed\n"
        self._send(403, body, "text/plain")
        return False

    def _events(self) -> None:
        """The frames as server-sent events, until the browser goes or the server ends."""
        self.send_response(200)
        self.send_header("Content-Type", "text/event-stream")
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.close_connection = True
        try:
            for frame in self.server.site.feed.frames():
                message = b": waiting\n\n"  # a comment: finds out whether the browser left
                if frame is not None:
                    message = f"data: {document_json(frame)}\n\n".encode()
                self.wfile.write(message)
                self.wfile.flush()
        except (BrokenPipeError, ConnectionResetError):
            self.server.site.report(f"a browser disconnected ({self.client_address[0]})")

    def _send(
        self, status: int, body: bytes, kind: str, headers: dict[str, str] | None = None
    ) -> None:
        self.send_response(status)
        self.send_header("Content-Type", kind)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        for key, value in (headers or {}).items():
            self.send_header(key, value)
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, format: str, *args: Any) -> None:
        """Quiet: the terminal shows the URL and how runs end, not every request."""


def _same(given: str, token: str) -> bool:
    """Whether `given` is the token, in constant time (as bytes: any text is compared)."""
    return secrets.compare_digest(given.encode("utf-8", "replace"), token.encode())


def _cookie(header: str, name: str) -> str:
    """The value of cookie `name` in a Cookie header, "" without it. Parsed here: a
    browser sends every cookie of 127.0.0.1 whatever the port, and the standard
    library's parser stops at the first it cannot read, another server's."""
    for part in header.split(";"):
        key, _, value = part.strip().partition("=")
        if key == name:
            return value
    return ""


def _control(length: str, body: BufferedIOBase) -> tuple[Action, float | None]:
    """The action and value a control request posts (`{"action": ..., "value": ...}`).

    Raises:
        ValueError: No JSON object of at most `MAX_BODY` bytes, an unknown action, or a
            speed outside (0, MAX_SPEED].
    """
    if not length.isdigit() or int(length) > MAX_BODY:
        raise ValueError(f"a control is a JSON object of at most {MAX_BODY} bytes")
    try:
        asked = json.loads(body.read(int(length)) or b"{}")
    except (UnicodeDecodeError, json.JSONDecodeError):
        asked = None
    if not isinstance(asked, dict):
        raise ValueError('a control is a JSON object: {"action": ..., "value": ...}')
    action, value = asked.get("action"), asked.get("value")
    if action not in ACTIONS:
        raise ValueError(f"action must be one of {', '.join(ACTIONS)}")
    if action != "speed":
        return action, None
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value <= MAX_SPEED:
        raise ValueError(f"speed must be a number in (0, {MAX_SPEED:g}]")
    return action, float(value)


class LiveServer(http.server.ThreadingHTTPServer):
    """The HTTP server of one site, on one address."""

    daemon_threads = True
    site: Site

    def __init__(self, address: tuple[str, int], family: int) -> None:
        self.address_family = family
        super().__init__(address, Handler)

    def handle_error(self, request: object, client_address: tuple[str, int]) -> None:
        """One line for a request that failed (a browser that left mid-answer), where
        the standard library prints a traceback."""
        error = sys.exc_info()[1]
        if isinstance(error, ConnectionError):
            self.site.report(f"a browser disconnected ({client_address[0]})")
        else:
            self.site.report(f"a request from {client_address[0]} failed: {error!r}")


def open_server(host: str, port: int) -> LiveServer:
    """A server listening on `host`:`port` (port 0: any free one), checked with the
    kernel to be the only socket this process listens on (`sim.outputs.web.sockets`);
    its `site` is the caller's to set before it serves.

    Raises:
        ServeError: The host cannot be resolved or bound, the port is taken, or the
            process listens elsewhere too.
    """
    try:
        family, _, _, _, address = socket.getaddrinfo(
            host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE
        )[0]
    except (socket.gaierror, UnicodeError) as err:
        raise ServeError(
            f"cannot resolve host {host!r} ({err}); allowed: an address or name of this machine"
        ) from None
    try:
        server = LiveServer((str(address[0]), int(address[1])), family)
    except OSError as err:
        if err.errno == errno.EADDRINUSE:
            raise ServeError(
                f"port {port} on {host} is in use; allowed: a free port (--port), or "
                "--port 0 for any"
            ) from None
        raise ServeError(f"cannot listen on {host}:{port} ({err.strerror})") from None
    asked = port or int(server.server_address[1])
    try:
        check_listening(str(address[0]), asked)
    except ServeError:
        server.server_close()
        raise
    return server
