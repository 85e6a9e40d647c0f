"""The observer that takes the frames, called by the physics loop at every step.

Between frames it collects the end-effector's trail, the contacts (a contact between
two frames shows in the next one) and the smallest clearance so far; whenever simulated
time crosses the next frame time i * speed / fps, it paints a frame with its text box
(time, distance to the target, smallest clearance, each motor's |tau| against its limit,
contacts) and hands it to the encoder. With a ghost it also measures, per frame, how far
apart the ghost's and the physics arm's joints and end-effector are in the image [px].
"""

from __future__ import annotations

import copy
import math
import time
from pathlib import Path
from typing import Any, Protocol

import mujoco
import numpy as np
from tqdm import tqdm

from sim.arm_mjcf import END_EFFECTOR_SITE, TARGET_SITE
from sim.choices import Array
from sim.outputs.video.options import MOTOR_ROWS, Image, RenderOptions
from sim.outputs.video.overlay import ALERT_RGB, MUTED_RGB, RGB, TEXT_RGB, Painter
from sim.outputs.video.scene import shown_geom
from sim.scenario import Scenario
from sim.trajectory import Contact

GEOMDIST = mujoco.mjtSensor.mjSENS_GEOMDIST  # the scene's clearance sensors


class Sink(Protocol):
    """Where the frames go, one at a time: the encoder, or a panel of a side-by-side."""

    def add_image(self, image: Image) -> None:
        """Take a frame (height, width, 3); the caller reuses the image's buffer."""
        ...


class Recorder:
    """The observer: collects the trail and contacts at every step, takes the frames."""

    def __init__(
        self,
        painter: Painter,
        writer: Sink,
        scenario: Scenario,
        options: RenderOptions,
        n_frames: int,
        progress: tqdm[Any],
        snapshots: list[mujoco.MjData] | None,
        stills: dict[int, Path],
    ) -> None:
        """An observer that has taken no frame yet.

        Args:
            painter: Paints each frame.
            writer: Where the frames go (the encoder's feeder, or a panel).
            scenario: The run's scenario (title, target, timestep).
            options: Frame rate [1/s] and speed of the video.
            n_frames: Frames to take.
            progress: Progress bar, advanced by one per frame.
            snapshots: Where to keep a copy of MjData at each frame, or None.
            stills: PNG paths of frames to keep as images, by frame index.
        """
        self.painter = painter
        self.writer = writer
        self.options = options
        self.n_frames = n_frames
        self.progress = progress
        self.snapshots = snapshots
        self.stills = stills
        self.still_images: dict[Path, Image] = {}
        # Two lines, so that a panel's label survives a long scenario name.
        self.title = (scenario.name, f"{scenario.variant}, {scenario.law_label}")
        self.target = np.array((scenario.target.x, scenario.target.y))
        self.half_dt = scenario.dt / 2
        model = painter.renderer.model
        self.ee = model.site(END_EFFECTOR_SITE).id
        # The bodies of hinges 2..n: their origins are the far ends of links 1..n-1.
        self.joint_bodies = model.jnt_bodyid[1:]
        distance = [i for i in range(model.nsensor) if model.sensor_type[i] == GEOMDIST]
        self.clearance_at = model.sensor_adr[distance]
        self.clearance = math.inf  # smallest signed distance of any pair so far [m]
        # The run's limit (set on the physics' model only), else the MJCF's own.
        limited = model.actuator_ctrllimited.astype(bool)
        self.limits = np.where(limited, model.actuator_ctrlrange[:, 1], np.inf)
        if options.torque_limit is not None:  # one for all or one per joint (`Plan.of`)
            self.limits = np.array(np.broadcast_to(options.torque_limit, limited.shape), float)
        self.ghost_px: list[float] = []
        # A trail point per half pixel of motion: smooth curves, no needless points.
        target = model.site(TARGET_SITE).pos
        self.min_step = 0.5 * painter.projection.metres_per_pixel(np.array(target))
        self.pending: list[Array] = []
        self.last: Array | None = None
        self.touching: set[int] = set()
        self.touch_label = ("", "")  # (arm geom, obstacle geom) of the latest contact
        self.contact_count = 0
        self.contact_frames = 0
        self.frames = 0
        self.frame_s = 0.0  # wall-clock time spent taking frames, physics excluded [s]

    def __call__(
        self, model: mujoco.MjModel, data: mujoco.MjData, contacts: list[Contact]
    ) -> None:
        """Note the step's end-effector position and contacts; take the frames now due."""
        ee = data.site_xpos[self.ee]
        if self.last is None or math.dist(ee[:2], self.last[:2]) >= self.min_step:
            self.last = ee.copy()
            self.pending.append(self.last)
        if len(self.clearance_at):
            self.clearance = min(self.clearance, float(np.min(data.sensordata[self.clearance_at])))
        if contacts:
            # Contacts between two frames show in the next one: none can go unseen.
            ids = self.painter.geom_ids
            for c in contacts:
                self.touching.update((shown_geom(ids, c.geom1), shown_geom(ids, c.geom2)))
            self.contact_count += len(contacts)
            self.touch_label = (contacts[-1].geom1, contacts[-1].geom2)
        while (
            self.frames < self.n_frames
            and data.time >= self.frames * self.options.speed / self.options.fps - self.half_dt
        ):
            self._take(data)

    def _take(self, data: mujoco.MjData) -> None:
        start = time.perf_counter()
        painter = self.painter
        if len(self.pending) > 1 or self.frames == 0:
            painter.trail.polyline(painter.projection.pixels(np.array(self.pending)))
            self.pending = self.pending[-1:]  # the next stretch starts where this one ends
        lines = self.hud_lines(data)
        if painter.ghost is not None:
            self.ghost_px.append(self._ghost_offset(data))
        image = painter.frame(data, self.touching, lines)
        self.writer.add_image(image)
        if self.touching:
            self.contact_frames += 1
            self.touching.clear()
        self.frame_s += time.perf_counter() - start
        if self.snapshots is not None:
            self.snapshots.append(copy.copy(data))
        if self.frames in self.stills:
            self.still_images[self.stills[self.frames]] = image.copy()
        self.frames += 1
        self.progress.update(1)

    def hud_lines(self, data: mujoco.MjData) -> list[tuple[str, RGB]]:
        """The text box's lines (text, colour) for the frame of `data`: title, time,
        distance to the target, smallest clearance so far, |tau| of each motor (against
        its limit), contacts."""
        ee = data.site_xpos[self.ee]
        distance = math.hypot(ee[0] - self.target[0], ee[1] - self.target[1])
        speed = f" x{self.options.speed:g}" if self.options.speed != 1 else ""
        clearance = "-" if math.isinf(self.clearance) else f"{self.clearance:.4f} m"
        # Short lines: the box must not hide the walls at the sizes people render.
        lines = [
            (self.title[0], MUTED_RGB),
            (self.title[1], MUTED_RGB),
            (f"t = {data.time:.2f} s{speed}", TEXT_RGB),
            (f"to target {distance:.4f} m", TEXT_RGB),
            (f"clearance {clearance}", ALERT_RGB if self.clearance < 0 else TEXT_RGB),
            *self._torque_lines(data),
        ]
        if self.touching:
            arm, obstacle = self.touch_label
            return [*lines, (f"CONTACT {arm}", ALERT_RGB), (obstacle, ALERT_RGB)]
        return [*lines, (f"contacts {self.contact_count}", TEXT_RGB)]

    def _torque_lines(self, data: mujoco.MjData) -> list[tuple[str, RGB]]:
        """|tau| of each motor as applied (after any clipping), against its limit; past
        `MOTOR_ROWS` motors, the one nearest its limit (the largest |tau| when none has
        one) and how many are at their limit."""
        tau = np.abs(data.actuator_force)
        at_limit = tau >= self.limits * (1 - 1e-9)
        if len(tau) <= MOTOR_ROWS:
            return [self._motor_line(j, tau, at_limit) for j in range(len(tau))]
        share = tau / self.limits  # 0 for a motor without a limit
        j = int(np.argmax(share if np.any(share > 0) else tau))
        count = int(np.count_nonzero(at_limit))
        summary = (f"max of {len(tau)}; {count} at limit", ALERT_RGB if count else TEXT_RGB)
        return [self._motor_line(j, tau, at_limit), summary]

    def _motor_line(self, j: int, tau: Array, at_limit: Array) -> tuple[str, RGB]:
        """Motor j's line: |tau_j| (`tau`, every motor's) [N m] against its limit, in the
        alert colour where it is `at_limit`."""
        limit = self.limits[j]
        if math.isinf(limit):
            return f"tau{j + 1} {tau[j]:7.0f} N m", TEXT_RGB
        return f"tau{j + 1} {tau[j]:5.0f}/{limit:g} N m", ALERT_RGB if at_limit[j] else TEXT_RGB

    def _ghost_offset(self, data: mujoco.MjData) -> float:
        """Largest image distance between the ghost's and the arm's joints between links
        or end-effector in this frame [px]."""
        ghost = self.painter.ghost
        assert ghost is not None
        arm = np.concatenate((data.xpos[self.joint_bodies], data.site_xpos[self.ee][None]))
        pixels = self.painter.projection.pixels
        apart = pixels(ghost.joints(data.time)[1:]) - pixels(arm)
        return float(np.max(np.hypot(apart[:, 0], apart[:, 1])))
