"""Wall-clock time kept to simulated time: what a live view (`sim.outputs.viewer`, and the
browser's, `sim.outputs.web.live`) does before it shows a state."""

from __future__ import annotations

import time
from collections.abc import Callable

MAX_LAG = 0.1  # [s] behind schedule beyond which pacing starts afresh (as MuJoCo's simulate)


class Pacer:
    """Sleeps until wall-clock time is due for a simulated time, at `speed`.

    Attributes:
        speed: Simulated seconds per wall-clock second.
        anchor: (simulated, wall) time [s] pacing counts from, None before the first state.
        restarts: Times the run fell `MAX_LAG` behind and pacing started afresh.
        slept: Wall-clock time spent asleep [s].
        started: Wall-clock time of the first state paced [s], or None.
    """

    def __init__(
        self,
        speed: float,
        clock: Callable[[], float] = time.perf_counter,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self.speed, self.clock, self.sleep = speed, clock, sleep
        self.anchor: tuple[float, float] | None = None
        self.restarts = 0
        self.slept = 0.0
        self.started: float | None = None

    def pace(self, t: float) -> None:
        """Wait until wall-clock time is due for simulated time `t` [s]."""
        now = self.clock()
        if self.started is None:
            self.started = now
        if self.anchor is not None:
            due = self.anchor[1] + (t - self.anchor[0]) / self.speed
            if now - due <= MAX_LAG:
                if due > now:
                    self.sleep(due - now)
                    self.slept += due - now
                return
            # Physics and drawing slower than asked: going on from here beats rushing
            # through the next stretch to catch up.
            self.restarts += 1
        self.anchor = (t, now)

    def again(self, speed: float) -> None:
        """Pace from the next state on at `speed` (a new speed, a resumed or restarted
        run), without counting a restart."""
        self.speed, self.anchor = speed, None
