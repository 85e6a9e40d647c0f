"""The live view's observer and its run (`sim.outputs.web.live`): the closed loop on
MuJoCo, watched at every step, a frame about `SYNC_RATE` times a wall-clock second
(the drawn geoms' poses from MuJoCo's data, the law's V and W at that state, the contacts
since the last frame), paced to simulated time / speed (`sim.outputs.pacing`), and run
again each time the page asks."""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from controller import forward_kinematics
from sim.errors import SimError
from sim.outputs.pacing import Pacer
from sim.outputs.video.ghost import Ghost
from sim.outputs.web.document import Mark, readout, stop_mark
from sim.outputs.web.feed import WAIT, Controls, Feed, LiveFrame, State
from sim.outputs.web.scene import (
    SceneLayout,
    ghost_poses,
    model_poses,
    rounded,
)
from sim.physics.loop import DynamicOptions, simulate_dynamic
from sim.scenario import Scenario
from sim.trajectory import Contact

SYNC_RATE = 30.0  # frames sent per wall-clock second [1/s]


class Restart(Exception):
    """The page asked for the run to begin again."""


class Ending(Exception):
    """The server is ending: the run stops where it is."""


class Watcher:
    """The observer: at every physics step notes the contacts; a frame
    every `SYNC_RATE`-th of a wall-clock second, paced."""

    def __init__(
        self,
        scenario: Scenario,
        layout: SceneLayout,
        ghost: Ghost | None,
        feed: Feed,
        controls: Controls,
        pacer: Pacer,
    ) -> None:
        self.scenario, self.layout, self.ghost = scenario, layout, ghost
        self.feed, self.controls, self.pacer = feed, controls, pacer
        self.law = scenario.control_law()
        self.target = np.array((scenario.target.x, scenario.target.y))
        self.half_dt = scenario.dt / 2
        self.restarted = False
        self.model: mujoco.MjModel | None = None  # of the latest step watched
        self.data: mujoco.MjData | None = None
        self.begin()

    def begin(self) -> None:
        """Ready for a run from t = 0."""
        self.next_frame = 0.0
        self.touching: set[tuple[str, str]] = set()
        self.marks: list[Mark] = []
        self.contacts = 0
        self.speed = self.controls.speed
        self.pacer.again(self.speed)

    def __call__(
        self, model: mujoco.MjModel, data: mujoco.MjData, contacts: list[Contact]
    ) -> None:
        """Note the step's contacts; show the state when a frame is due.

        Raises:
            Restart: The page asked for the run to begin again.
            Ending: The server is ending.
        """
        self.model, self.data = model, data
        pairs = {(c.geom1, c.geom2) for c in contacts}
        for a, b in sorted(pairs - self.touching):
            self.marks.append(Mark(data.time, "contact", f"{a}|{b}"))
        self.touching = pairs
        self.contacts += len(contacts)
        if data.time < self.next_frame - self.half_dt:
            return
        self._wait_while_paused(model, data)
        self.pacer.pace(data.time)
        self.publish(model, data, "running")
        self.next_frame = data.time + self.speed / SYNC_RATE

    def publish(self, model: mujoco.MjModel, data: mujoco.MjData, state: State) -> None:
        """The state of `data` as the latest frame."""
        t = float(data.time)
        pose = model_poses(data, self.layout)
        if self.ghost is not None:
            pose = np.concatenate((pose, ghost_poses(self.ghost, t)))
        q, w = data.qpos.copy(), data.qvel.copy()
        p = forward_kinematics(self.scenario.geometry, q)
        watched = self.law.watch(p, q, w, t=t)
        values = readout(
            np.array([t]),
            np.array([np.linalg.norm(p - self.target)]),
            np.array([watched.V]),
            np.asarray(watched.W, np.float64).reshape(1, -1),
            np.array([self.contacts]),
        )[0]
        frame = LiveFrame(
            round(t, 9),
            rounded(pose.reshape(-1)),
            rounded(np.array([*p, 0.0])),
            values,
            (),
            state,
            self.speed,
            self.restarted,
        )
        self.feed.publish(frame, self.marks)
        self.marks, self.contacts, self.restarted = [], 0, False

    def _wait_while_paused(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Return once the run may go on, pacing afresh after a pause or at a new speed.

        Raises:
            Restart: The page asked for the run to begin again.
            Ending: The server is ending.
        """
        controls, paused = self.controls, False
        with controls.changed:
            while True:
                if self.feed.ending:
                    raise Ending
                if controls.restart:
                    controls.restart = False
                    raise Restart
                if not controls.paused:
                    break
                if not paused:
                    self.publish(model, data, "paused")
                    paused = True
                controls.changed.wait(WAIT)
            speed = controls.speed
        if paused or speed != self.speed:
            self.speed = speed
            self.pacer.again(speed)


def run_forever(
    scenario: Scenario,
    t_final: float,
    watcher: Watcher,
    controls: Controls,
    feed: Feed,
    report: Callable[[str], None],
) -> None:
    """Run the scenario with `watcher` again and again, each time the page asks for it,
    until the server ends; say how each run ended through `report`."""
    options = DynamicOptions.sampled(scenario.dt)
    while not feed.ending:
        try:
            trajectory = simulate_dynamic(
                scenario, watcher.law, t_final, options, observer=watcher
            )
        except Restart:
            _next_run(watcher)
            continue
        except Ending:
            return
        except SimError as failed:  # a law that refused or raised: the run ends there
            report(f"run {feed.run + 1} failed: {failed}")
        else:
            stop = trajectory.stop
            ended = f"stopped: {stop.message}" if stop is not None else "reached t_final"
            report(f"run {feed.run + 1} {ended} at t = {trajectory.t[-1]:g} s")
            if stop is not None:
                watcher.marks.append(stop_mark(stop))
        if watcher.model is not None and watcher.data is not None:
            watcher.publish(watcher.model, watcher.data, "ended")
        with controls.changed:  # an ended run waits, as if paused: play or restart it
            controls.paused = True
            while controls.paused and not (controls.restart or feed.ending):
                controls.changed.wait(WAIT)
            if feed.ending:
                return
            controls.restart, controls.paused = False, False
        _next_run(watcher)


def _next_run(watcher: Watcher) -> None:
    """The watcher ready for a new run, whose first frame says so (`Feed.publish`)."""
    watcher.restarted = True
    watcher.begin()
