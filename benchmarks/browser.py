"""A headless Chromium for the tests and the viewer's benchmark, driven over the DevTools
protocol through a pipe.

`Browser` starts Debian's `chromium` with `--remote-debugging-pipe`: the browser reads
the protocol's commands from its file descriptor 3 and writes its answers and events to
4, each message one JSON text ended by a NUL byte. No port is opened, and no package is
needed beyond the standard library, numpy and Pillow. WebGL works in the headless build
by SwiftShader, a GPU on the CPU.

    with Browser(640, 480) as browser:
        browser.open(url)
        browser.wait_for("window.viewer && window.viewer.ready")
        pixels = browser.screenshot()
        assert browser.problems == []

`Browser.problems` holds whatever the page reported as going wrong, nothing filtered out.
A page without an icon of its own makes the browser ask its server for `/favicon.ico`,
and a server without one answers 404, which arrives as the problem "network error:
Failed to load resource: the server responded with a status of 404 (File not found)
(http://127.0.0.1:.../favicon.ico)". A test page can name an empty icon,
`<link rel="icon" href="data:,">`, so that nothing is asked for; or its test can leave
that one line out of what it asserts.
"""

from __future__ import annotations

import base64
import io
import itertools
import json
import os
import queue
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable
from typing import IO, Any

import numpy as np
from PIL import Image

from sim.json_document import Document

# The browser's switches besides the window's size and the profile's folder.
FLAGS = (
    "--headless",  # no display: Chromium's own headless mode, a real browser without a window
    "--no-sandbox",  # as root, Chromium refuses to start with its sandbox (status 1)
    "--remote-debugging-pipe",  # the protocol on file descriptors 3 and 4, no port
    # No first-run tab, default-browser question or extension, should a newer build have any.
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-extensions",
    # WebGL on SwiftShader, the same pixels on every machine; without a GPU Chromium falls
    # back to it anyway, but warns (a problem) unless the fallback is asked for.
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
)
STDERR_TAIL = 2000  # how much of the end of the browser's stderr an error quotes [bytes]
CONSOLE_PROBLEMS = {"error", "warning", "assert"}  # the console messages that are problems


class BrowserError(RuntimeError):
    """The browser refused a command, or ended while something waited for it."""


def chromium() -> str | None:
    """The path of the `chromium` on PATH, or None where there is none."""
    return shutil.which("chromium")


class Browser:
    """One headless Chromium with one page; a context manager that ends the browser.

    `timeout` bounds each wait for the browser (its start, a command's answer, a page's
    load); `wait_for` has its own. Every wait that runs out raises TimeoutError naming
    what it waited for; a browser that ends early raises BrowserError quoting its stderr.
    """

    problems: list[str]
    """Each console message of type error, warning or assert, each uncaught exception,
    each log entry of level error or warning (network errors included, the favicon's 404
    too: see the module's docstring), and a crash of the page, one line each with the URL
    and line where the browser gives them, in the order they arrived."""

    def __init__(self, width: int = 800, height: int = 600, timeout: float = 30.0) -> None:
        path = chromium()
        if path is None:
            raise BrowserError("no chromium on PATH")
        self.timeout = timeout
        self.problems = []
        self._ids = itertools.count(1)
        self._waiting: dict[int, queue.SimpleQueue[Document]] = {}
        self._handlers: list[Callable[[str, Document], None]] = [self._collect]
        self._lock = threading.Lock()
        self._write_lock = threading.Lock()
        self._ended: str | None = None  # why the pipe from the browser ended
        self._crashed = False  # the page's renderer, that is
        self._session: str | None = None
        self._closed = False
        # The profile, and the browser's temporary files (its singleton socket, which it
        # leaves behind when it is terminated): one folder to remove.
        self._folder = tempfile.mkdtemp(prefix="browser-")
        profile, scratch = os.path.join(self._folder, "profile"), os.path.join(self._folder, "tmp")
        os.mkdir(scratch)
        self._stderr: IO[bytes] = tempfile.TemporaryFile(prefix="browser-stderr-")
        commands_read, self._commands = os.pipe()
        self._answers, answers_write = os.pipe()
        try:
            # The browser's end of each pipe goes to its stdin and stdout, and a shell
            # moves them to 3 and 4 before it becomes the browser: `pass_fds` keeps a
            # descriptor's number, whichever it is, and is no way to choose it.
            self._process: subprocess.Popen[bytes] | None = subprocess.Popen(
                [
                    "/bin/sh",
                    "-c",
                    'exec 3<&0 4>&1 </dev/null >/dev/null && exec "$@"',
                    "sh",
                    path,
                    *FLAGS,
                    f"--user-data-dir={profile}",
                    f"--window-size={width},{height}",
                    "about:blank",
                ],
                stdin=commands_read,
                stdout=answers_write,
                stderr=self._stderr,
                env={**os.environ, "TMPDIR": scratch},
                start_new_session=True,  # a process group of its own, its helpers in it
            )
        except BaseException:
            for handle in (self._commands, self._answers):
                os.close(handle)
            self._process = None
            self.close()
            raise
        finally:
            os.close(commands_read)
            os.close(answers_write)
        self._reader = threading.Thread(target=self._read, name="browser-pipe", daemon=True)
        self._reader.start()
        try:
            self._attach(width, height)
        except BaseException:
            self.close()
            raise

    def _attach(self, width: int, height: int) -> None:
        """Attach to the page that the browser opened (one of its own where none is
        listed yet) and enable the domains whose events are collected."""
        pages = [
            target
            for target in self._send("Target.getTargets")["targetInfos"]
            if target["type"] == "page"
        ]
        if pages:
            target = pages[0]["targetId"]
        else:
            target = self._send("Target.createTarget", {"url": "about:blank"})["targetId"]
        attach = {"targetId": target, "flatten": True}
        self._session = self._send("Target.attachToTarget", attach)["sessionId"]
        # The window's size is the viewport's only where the browser draws no toolbar;
        # headless Chromium draws one (its omnibox is a target of type browser_ui), and
        # the page would be shown some 140 pixels less high than asked.
        self.send(
            "Emulation.setDeviceMetricsOverride",
            {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False},
        )
        for domain in ("Runtime", "Page", "Log"):
            self.send(f"{domain}.enable")
        self.send("Page.setLifecycleEventsEnabled", {"enabled": True})

    # The pipe.

    def _read(self) -> None:
        """The reader thread: split what the browser writes at each NUL, answer each
        waiting command by its id, and hand each event to the handlers."""
        buffer = b""
        try:
            while chunk := os.read(self._answers, 1 << 16):
                *messages, buffer = (buffer + chunk).split(b"\0")
                for text in messages:
                    self._dispatch(json.loads(text))
            reason = "it closed its pipe"
        except Exception as error:  # the pipe closed under the thread, or no JSON
            reason = f"reading its pipe failed: {error!r}"
        with self._lock:
            self._ended = reason
            self._answer_all({})  # the waiters find `_ended`

    def _answer_all(self, reply: Document) -> None:
        """Wake every command that waits for an answer with `reply` (under the lock)."""
        for answer in self._waiting.values():
            answer.put(reply)

    def _dispatch(self, message: Document) -> None:
        """Route one message from the browser: an answer to its command, an event of the
        page's session to each handler."""
        if "id" in message:
            with self._lock:
                answer = self._waiting.get(message["id"])
            if answer is not None:
                answer.put(message)
            return
        if message.get("sessionId", self._session) != self._session:
            return
        for handler in list(self._handlers):
            try:
                handler(message["method"], message.get("params", {}))
            except Exception as error:  # a handler's bug must not stop the reader
                self.problems.append(f"event handler failed on {message['method']}: {error!r}")

    def _send(
        self, method: str, params: Document | None = None, timeout: float | None = None
    ) -> Any:
        """A command to the browser itself (no session); its result."""
        return self._command(method, params or {}, None, timeout)

    def send(
        self, method: str, params: Document | None = None, timeout: float | None = None
    ) -> Any:
        """A command of the protocol to the page; its result. Raises BrowserError if the
        browser refuses it or ends, TimeoutError without an answer within `timeout`."""
        return self._command(method, params or {}, self._session, timeout)

    def _command(
        self, method: str, params: Document, session: str | None, timeout: float | None
    ) -> Any:
        if self._closed:
            raise BrowserError(f"the browser is closed: no {method}")
        if self._crashed and session is not None:
            raise BrowserError(f"the page crashed: no {method}")
        timeout = self.timeout if timeout is None else timeout
        message: Document = {"id": next(self._ids), "method": method, "params": params}
        if session is not None:
            message["sessionId"] = session
        answer: queue.SimpleQueue[Document] = queue.SimpleQueue()
        with self._lock:
            if self._ended is not None:
                raise self._gone(f"before {method} was sent")
            self._waiting[message["id"]] = answer
        try:
            data = json.dumps(message).encode() + b"\0"
            with self._write_lock:
                try:
                    while data:
                        data = data[os.write(self._commands, data) :]
                except OSError as error:
                    raise self._gone(f"while {method} was sent ({error})") from error
            try:
                reply = answer.get(timeout=timeout)
            except queue.Empty:
                raise TimeoutError(
                    f"no answer from the browser to {method} within {timeout:g} s"
                ) from None
        finally:
            with self._lock:
                self._waiting.pop(message["id"], None)
        if "error" in reply:
            refusal = reply["error"]
            raise BrowserError(
                f"{method} refused: {refusal.get('message')} {refusal.get('data', '')}".rstrip()
            )
        if "result" not in reply:
            raise self._gone(f"before it answered {method}")
        return reply["result"]

    def _gone(self, what: str) -> BrowserError:
        """The error for a browser that ended (or is ending) while it was needed."""
        code = None if self._process is None else self._process.poll()
        if code is None and self._process is not None:
            try:
                code = self._process.wait(timeout=2)
            except subprocess.TimeoutExpired:
                pass
        state = "is ending" if code is None else f"exited with status {code}"
        return BrowserError(
            f"the browser {state} ({self._ended or 'its pipe broke'}) {what}; "
            f"the end of its stderr:\n{self.stderr_tail()}"
        )

    def stderr_tail(self) -> str:
        """The last lines the browser wrote to its stderr."""
        try:
            size = self._stderr.seek(0, os.SEEK_END)
            self._stderr.seek(max(0, size - STDERR_TAIL))
            return self._stderr.read().decode(errors="replace")
        except (OSError, ValueError):  # already closed
            return ""

    # Events.

    def _collect(self, method: str, params: Document) -> None:
        """The problem collector: each event that tells of something wrong, one line."""
        if method == "Runtime.consoleAPICalled" and params["type"] in CONSOLE_PROBLEMS:
            text = " ".join(_remote_text(arg) for arg in params.get("args", []))
            frames = params.get("stackTrace", {}).get("callFrames", [])
            where = _place(frames[0]) if frames else ""
            self.problems.append(f"console.{params['type']}: {text}{where}")
        elif method == "Runtime.exceptionThrown":
            details = params["exceptionDetails"]
            exception = details.get("exception", {})
            text = exception.get("description") or _remote_text(exception) or details["text"]
            first = text.splitlines()[0] if text else details["text"]
            self.problems.append(f"uncaught exception: {first}{_place(details)}")
        elif method == "Log.entryAdded" and params["entry"]["level"] in {"error", "warning"}:
            entry = params["entry"]
            self.problems.append(
                f"{entry['source']} {entry['level']}: {entry['text']}{_place(entry)}"
            )
        elif method == "Inspector.targetCrashed":
            self.problems.append("the page crashed")
            self._crashed = True
            with self._lock:  # its commands would wait for an answer in vain
                self._answer_all({"error": {"message": "the page crashed"}})

    def _wait_event(
        self,
        what: str,
        matches: Callable[[str, Document], bool],
        start: Callable[[], Any],
        timeout: float,
    ) -> Any:
        """Run `start` and wait for the first event that `matches`; `start`'s result."""
        seen = threading.Event()

        def handler(method: str, params: Document) -> None:
            if matches(method, params):
                seen.set()

        self._handlers.append(handler)
        try:
            result = start()
            deadline = time.monotonic() + timeout
            while not seen.wait(min(0.1, max(0.0, deadline - time.monotonic()))):
                if self._ended is not None:
                    raise self._gone(f"before the {what}")
                if time.monotonic() >= deadline:
                    raise TimeoutError(f"no {what} within {timeout:g} s")
            return result
        finally:
            self._handlers.remove(handler)

    # The page.

    def open(self, url: str, timeout: float | None = None) -> None:
        """Navigate the page to `url` and wait for its load event.

        Raises BrowserError where the navigation fails (no server, say), TimeoutError
        where the page does not load within `timeout` (the browser's own where None)."""
        timeout = self.timeout if timeout is None else timeout
        navigation: Document = {}

        def loaded(method: str, params: Document) -> bool:
            # The load event of this navigation's document, not a late one of the last.
            return (
                method == "Page.lifecycleEvent"
                and params["name"] == "load"
                and params["loaderId"] == navigation.get("loaderId")
            )

        def navigate() -> None:
            navigation.update(self.send("Page.navigate", {"url": url}))
            if navigation.get("errorText"):
                raise BrowserError(f"opening {url} failed: {navigation['errorText']}")
            if "loaderId" not in navigation:  # the same document (a new #fragment)
                raise _SameDocument

        try:
            self._wait_event(f"load event of {url}", loaded, navigate, timeout)
        except _SameDocument:
            pass

    def evaluate(self, expression: str, await_promise: bool = False) -> Any:
        """The value of a JavaScript expression in the page, as JSON makes it (undefined
        as None; NaN, the infinities and -0 as floats); with
        `await_promise`, what its promise resolves to.

        Raises AssertionError with the exception's text where the expression throws or
        its promise is rejected."""
        reply = self.send(
            "Runtime.evaluate",
            {"expression": expression, "returnByValue": True, "awaitPromise": await_promise},
        )
        details = reply.get("exceptionDetails")
        if details is not None:
            exception = details.get("exception", {})
            text = exception.get("description") or _remote_text(exception) or details["text"]
            raise AssertionError(f"{expression!r} threw {text}{_place(details)}")
        return _value(reply["result"])

    def wait_for(self, expression: str, timeout: float = 20.0, interval: float = 0.05) -> Any:
        """Evaluate `expression` every `interval` seconds until its value is truthy (in
        JavaScript's sense: 0, "", null, undefined, NaN and false are not); that value.

        Raises TimeoutError with the last value where none is truthy within `timeout`,
        AssertionError at once where the expression throws (or is no expression)."""
        deadline = time.monotonic() + timeout
        truthy = f"(async () => {{ const v = await (\n{expression}\n); return [!!v, v]; }})()"
        while True:
            ok, value = self.evaluate(truthy, await_promise=True)
            if ok:
                return value
            if time.monotonic() >= deadline:
                raise TimeoutError(
                    f"{expression!r} was not true within {timeout:g} s; its last value: {value!r}"
                )
            time.sleep(interval)

    def screenshot(self) -> np.ndarray:
        """What the page shows: the viewport's pixels, (height, width, 3) uint8 RGB."""
        data = base64.b64decode(self.send("Page.captureScreenshot", {"format": "png"})["data"])
        with Image.open(io.BytesIO(data)) as image:
            return np.array(image.convert("RGB"))

    # The end.

    def close(self) -> None:
        """End the browser (asked first, then terminated, then killed) and remove its
        profile. Idempotent; `with` calls it, and so does a start that fails."""
        if self._closed:
            return
        process = self._process
        if process is not None and process.poll() is None and self._ended is None:
            try:
                self._send("Browser.close", timeout=5)
            except (BrowserError, TimeoutError):
                pass
        self._closed = True
        self._process = None
        if process is not None:
            for stop in (None, signal.SIGTERM, signal.SIGKILL):
                if stop is not None:
                    _signal_group(process, stop)
                try:
                    process.wait(timeout=5)
                    break
                except subprocess.TimeoutExpired:
                    continue
            os.close(self._commands)
            self._reader.join(timeout=5)
            if not self._reader.is_alive():  # else the thread may read it yet: left open
                os.close(self._answers)
        self._stderr.close()
        shutil.rmtree(self._folder, ignore_errors=True)

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()


class _SameDocument(Exception):
    """A navigation within the document: there is no load event to wait for."""


def _signal_group(process: subprocess.Popen[bytes], stop: int) -> None:
    """Send `stop` to the browser's process group (its helpers too) while the browser,
    unreaped, still holds the group's id."""
    try:
        os.killpg(process.pid, stop)
    except ProcessLookupError:
        pass


def _place(where: Document) -> str:
    """Where an event's source is, as " (url:line:column)", 1-based (the protocol counts
    from 0), or as much of that as the event gives: a data: page's has no URL."""
    url, line = where.get("url") or "", where.get("lineNumber")
    if line is None:
        return f" ({url})" if url else ""
    position = f"{line + 1}:{where.get('columnNumber', 0) + 1}"
    return f" ({url}:{position})" if url else f" (line {position})"


def _remote_text(remote: Document) -> str:
    """A console argument or thrown value as text: a primitive's value, else its
    description."""
    if "value" in remote:
        value = remote["value"]
        return value if isinstance(value, str) else json.dumps(value)
    return str(remote.get("unserializableValue") or remote.get("description") or "")


_UNSERIALIZABLE = {"NaN": float("nan"), "Infinity": float("inf"), "-Infinity": float("-inf")}


def _value(remote: Document) -> Any:
    """A Runtime.RemoteObject returned by value as Python."""
    if "value" in remote:
        return remote["value"]
    special = remote.get("unserializableValue")
    if special is None:
        return None  # undefined
    return -0.0 if special == "-0" else _UNSERIALIZABLE[special]
