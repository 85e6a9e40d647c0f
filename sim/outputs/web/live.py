"""The closed loop live in a browser: `python -m sim view SCENARIO --web` (`sim.cli.view`).

The physics is `sim.physics.loop.simulate_dynamic`'s, on a thread of its own
(`sim.outputs.web.watcher`): MuJoCo integrates the law's torques, and the observer only
watches and hands frames to the browsers (`sim.outputs.web.feed`), which read them from
the server (`sim.outputs.web.server`) as server-sent events (`static/viewer.js`).
"""

from __future__ import annotations

import secrets
import threading
from collections.abc import Callable
from urllib.parse import urlunsplit

from sim.errors import RunFailed
from sim.outputs.pacing import Pacer
from sim.outputs.video.ghost import Ghost
from sim.outputs.web.document import LABELS, VERSION, SceneDocument, document_json
from sim.outputs.web.feed import WAIT, Controls, Feed
from sim.outputs.web.replay import FRAME_STEP
from sim.outputs.web.scene import (
    scene_layout,
    scene_model,
)
from sim.outputs.web.server import LiveServer, Site, open_server
from sim.outputs.web.watcher import Watcher, run_forever
from sim.scenario import Scenario


def serve_live(
    scenario: Scenario,
    host: str = "127.0.0.1",
    port: int = 0,
    speed: float = 1.0,
    t_final: float | None = None,
    report: Callable[[str], None] = print,
) -> None:
    """Serve the closed loop of `scenario` live to browsers until interrupted (Ctrl-C,
    SIGTERM, SIGHUP: `sim.signals`), then close every socket and end every thread.

    Args:
        scenario: What to run (its avoidance variant and law included).
        host: The address to listen on: 127.0.0.1 unless the user chose another.
        port: The port; 0 for any free one.
        speed: Simulated seconds per wall-clock second at first.
        t_final: End time of each run [s]; None for the scenario's.
        report: Prints one line: the URL, then how each run ended.

    Raises:
        ServeError: The server cannot listen there, or the process listens elsewhere.
        RunFailed: The run's thread failed (a bug, not a run that stopped: those wait
            for a restart).
    """
    server = open_server(host, port)  # first: a port in use is said at once
    try:
        _serve(server, scenario, host, speed, t_final, report)
    finally:
        server.server_close()


def _serve(
    server: LiveServer,
    scenario: Scenario,
    host: str,
    speed: float,
    t_final: float | None,
    report: Callable[[str], None],
) -> None:
    """`serve_live` on a server that listens: the run's thread and the server's, until
    interrupted; both ended on the way out.

    The main thread waits on an event the run's thread sets as it ends, never in a
    join: a signal that interrupts `Thread.join` (Python 3.11) leaves the thread marked
    ended while it runs, and the interpreter would exit under MuJoCo's feet."""
    t_final = scenario.t_final if t_final is None else t_final
    model = scene_model(scenario, t_final)
    ghost = Ghost.of(scenario, t_final, FRAME_STEP)
    layout = scene_layout(model, ghost)
    document = SceneDocument(
        VERSION,
        scenario.name,
        f"{scenario.variant} variant, {scenario.law_label}, live on MuJoCo",
        layout,
        LABELS,
        FRAME_STEP,
        None,
        (),
        (),
    )
    feed, controls = Feed(), Controls(speed)
    bound = int(server.server_address[1])
    server.site = Site(
        secrets.token_urlsafe(24),
        f"lyapunov_arm_{bound}",
        document_json(document).encode(),
        feed,
        controls,
        report,
    )
    shown = f"[{host}]" if ":" in host else host
    url = urlunsplit(("http", f"{shown}:{bound}", "/", f"token={server.site.token}", ""))
    watcher = Watcher(scenario, layout, ghost, feed, controls, Pacer(speed))
    done, failed = threading.Event(), list[BaseException]()

    def physics() -> None:
        try:
            run_forever(scenario, t_final, watcher, controls, feed, report)
        except Exception as error:  # said by the main thread, in one line
            failed.append(error)
        finally:
            done.set()

    running = threading.Thread(target=physics, name="physics")
    serving = threading.Thread(target=server.serve_forever, name="server")
    try:
        running.start()
        serving.start()
        report(f"open {url}")
        while not done.wait(WAIT):
            pass
    finally:
        with feed.changed:
            feed.ending = True
            feed.changed.notify_all()
        with controls.changed:
            controls.changed.notify_all()
        if serving.is_alive():
            server.shutdown()
        for thread in (running, serving):
            if thread.ident is not None:  # started
                thread.join()
    if failed:
        raise RunFailed(f"the live run failed: {type(failed[0]).__name__}: {failed[0]}")
