"""What passes between the run's thread and the browsers' (`sim.outputs.web.live`): the
latest frame with the marks since the last (`Feed`), and what the page asks of the run
(`Controls`), each under a lock with its condition."""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Literal

from sim.choices import Array
from sim.outputs.web.document import Mark

MAX_SPEED = 16.0  # the fastest a page may ask for [simulated s per wall-clock s]
WAIT = 0.5  # [s] a waiting thread looks up to see whether the server is ending
State = Literal["running", "paused", "ended"]
Action = Literal["pause", "play", "restart", "speed"]
ACTIONS: tuple[Action, ...] = ("pause", "play", "restart", "speed")


@dataclass(frozen=True)
class LiveFrame:
    """One frame as the page reads it from `events` (`static/viewer.js`).

    Attributes:
        t: Simulated time [s].
        pose: Each moving geom's position [m] and quaternion (7 g,).
        ee: The end-effector [m].
        values: The readout's values (`document.LABELS`).
        marks: What the slider would mark, since the frame before.
        state: "running", "paused" or "ended".
        speed: Simulated seconds per wall-clock second.
        restarted: The first frame of a run begun again.
    """

    t: float
    pose: Array
    ee: Array
    values: Array
    marks: tuple[Mark, ...]
    state: State
    speed: float
    restarted: bool


@dataclass
class Feed:
    """The frames from the run's thread to the browsers' threads.

    Attributes:
        frame: The latest frame, or None before the first.
        serial: Counts the frames published.
        run: Counts the runs begun (a restart begins one).
        marks: Every mark of the current run so far.
        ending: Set when the server ends.
    """

    frame: LiveFrame | None = None
    serial: int = 0
    run: int = 0
    marks: list[Mark] = field(default_factory=list)
    ending: bool = False
    changed: threading.Condition = field(default_factory=threading.Condition)

    def publish(self, frame: LiveFrame, marks: list[Mark]) -> None:
        """Make `frame` the latest, with the marks since the last; the first frame of a
        run begun again (`restarted`) begins the run's count and marks afresh, under the
        same lock, so that no browser sees an old frame as the new run's."""
        with self.changed:
            if frame.restarted:
                self.run += 1
                self.marks = []
            self.frame = frame
            self.marks += marks
            self.serial += 1
            self.changed.notify_all()

    def frames(self) -> Iterator[LiveFrame | None]:
        """Each new frame as it comes for one browser, with the marks it has not seen,
        and None every `WAIT` without one (for the caller to find out whether the
        browser is still there); ends when the server ends."""
        seen, run, marks = 0, -1, 0
        while True:
            with self.changed:
                if self.serial == seen and not self.ending:
                    self.changed.wait(WAIT)
                if self.ending:
                    return
                if self.serial == seen or self.frame is None:
                    frame = None
                else:
                    restarted = run not in (-1, self.run)
                    if self.run != run:
                        run, marks = self.run, 0
                    new = tuple(self.marks[marks:])
                    restarted = restarted or self.frame.restarted
                    frame = dataclasses.replace(self.frame, marks=new, restarted=restarted)
                    seen, marks = self.serial, len(self.marks)
            yield frame


@dataclass
class Controls:
    """What the page asks of the run, under one lock with its condition.

    Attributes:
        speed: Simulated seconds per wall-clock second.
        paused: Whether the run waits.
        restart: Whether the run is to begin again.
    """

    speed: float
    paused: bool = False
    restart: bool = False
    changed: threading.Condition = field(default_factory=threading.Condition)

    def apply(self, action: Action, value: float | None) -> None:
        """Take one of the page's actions."""
        with self.changed:
            if action == "pause":
                self.paused = True
            elif action == "play":
                self.paused = False
            elif action == "restart":
                self.restart, self.paused = True, False
            elif value is not None:
                self.speed = value
            self.changed.notify_all()
