"""The closed loop live in MuJoCo's passive viewer: `python -m sim view` (`sim.cli.view`).

The physics is `sim.physics.loop.simulate_dynamic`'s: MuJoCo integrates the controller's
torques, and the observer here only watches. About 60 times a wall-clock second it adds
the end-effector's new trail points to the viewer's `user_scn` as capsules, shows the
state and sleeps so that wall-clock time tracks simulated time / speed. The viewer draws
the contacts (points and force arrows) and the target site itself.

The view looks straight down on what the videos frame (`sim.outputs.video.framing`):
the rectangle or the arm's reach, and every obstacle's path over the run. The viewer is
handed a display copy of the scene (its own MjModel and MjData), into which the
observer copies the state before each sync, the moving obstacles' mocap poses included:
`Handle.sync` writes the GUI's input (reset, keyframes, joint and control sliders,
mouse perturbations, physics options) into the MjModel and MjData it was given, and
none of that may reach the run.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from sim.arm_mjcf import END_EFFECTOR_SITE
from sim.choices import Array
from sim.outputs.pacing import Pacer
from sim.outputs.video.framing import place_camera, scenario_extent
from sim.outputs.window import Viewer, passive_viewer
from sim.physics.loop import DynamicOptions, simulate_dynamic
from sim.physics.scene import KEYFRAME, build_model
from sim.scenario import Scenario
from sim.stop import Stop
from sim.trajectory import Contact

SYNC_RATE = 60.0  # viewer syncs per wall-clock second [1/s]: a monitor's refresh
TRAIL_STEP = 0.005  # [m] end-effector motion between trail points, at first
TRAIL_RADIUS = 0.012  # [m] of the trail's capsules: thinner than the links (0.02 m)
TRAIL_RGBA = np.array((1.0, 0.65, 0.16, 1.0), np.float32)  # of the trail: the videos' colour
# Trail capsules at most. The viewer draws every user geom in every frame, in software
# GL on machines without a GPU; a long run would otherwise grow the scene without bound.
MAX_TRAIL = 2000
# Contact markers [m]. MuJoCo scales its defaults by the scene's mean size (about 4 m for
# these walls), which would make each marker a metre wide over links 0.02 m thick.
FORCE_SCALE = 2e-3  # [m/N] length of a force arrow: Scenario 2's wall contact, ~300 N: 0.6 m
FORCE_WIDTH = 0.03
CONTACT_WIDTH = 0.08
CONTACT_HEIGHT = 0.02
CONTACT_FLAGS = (mujoco.mjtVisFlag.mjVIS_CONTACTPOINT, mujoco.mjtVisFlag.mjVIS_CONTACTFORCE)
CAMERA = "workspace"  # the scene's fixed camera (`sim.physics.scene`), which the videos use
VIEW_ASPECT = 4 / 3  # width / height of the window the view is framed for
TARGET_GROUP = 1  # the site group of the target (and of the end-effector)
# What is copied to the display: time, positions, velocities, controls, applied forces,
# and the mocap bodies' poses, which put the moving obstacles where the physics has them.
INTEGRATION = mujoco.mjtState.mjSTATE_INTEGRATION


class WindowClosed(Exception):
    """The user closed the viewer's window; the run ends there.

    Attributes:
        t: Simulated time of the last state shown [s].
    """

    def __init__(self, t: float) -> None:
        super().__init__(f"the window was closed at t = {t:.3f} s")
        self.t = t


Launcher = Callable[[mujoco.MjModel, mujoco.MjData], Viewer]


class LiveView:
    """The observer: trail and pacing at every step, a sync every 1/60 s of wall time."""

    def __init__(
        self,
        viewer: Viewer,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        speed: float,
        clock: Callable[[], float] = time.perf_counter,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        """An observer that has shown nothing yet.

        Args:
            viewer: The viewer's handle.
            model: The display copy of the scene the viewer was launched with.
            data: Its MjData, which the run's state is copied into before each sync.
            speed: Simulated seconds per wall-clock second.
            clock: Wall-clock time [s].
            sleep: Waits the given wall-clock time [s].
        """
        self.viewer, self.shown_model, self.shown = viewer, model, data
        self.pacer = Pacer(speed, clock, sleep)
        self.ee = model.site(END_EFFECTOR_SITE).id
        self.sync_dt = speed / SYNC_RATE  # simulated time between syncs [s]
        self.half_dt = model.opt.timestep / 2
        self.state = np.zeros(mujoco.mj_stateSize(model, INTEGRATION))
        self.max_trail = min(MAX_TRAIL, viewer.user_scn.maxgeom)
        self.trail_step = TRAIL_STEP
        self.points: list[Array] = []
        self.drawn = 0  # trail capsules already in user_scn
        self.thinned = 0  # times the trail was thinned to half its points
        self.t = 0.0  # simulated time of the latest step [s]
        self.steps = self.syncs = self.contact_count = 0
        self.next_sync = 0.0  # [s] simulated

    def __call__(
        self, model: mujoco.MjModel, data: mujoco.MjData, contacts: list[Contact]
    ) -> None:
        """Note the step's end-effector position; show the state when a sync is due.

        Raises:
            WindowClosed: The user closed the window.
        """
        self.steps += 1
        self.t = data.time
        self.contact_count += len(contacts)
        ee = data.site_xpos[self.ee]
        if not self.points or math.dist(ee[:2], self.points[-1][:2]) >= self.trail_step:
            self.points.append(ee.copy())
            if len(self.points) > self.max_trail + 1:
                self._thin()
        if data.time >= self.next_sync - self.half_dt:
            self._show(model, data)
            self.next_sync = (math.floor((data.time + self.half_dt) / self.sync_dt) + 1) * (
                self.sync_dt
            )

    def _thin(self) -> None:
        """Every other point kept, and points twice as far apart from now on.

        Dropping the oldest points instead would erase where the arm came from, which is
        what a trail is for; at half the resolution the whole path stays.
        """
        kept = self.points[::2]
        if kept[-1] is not self.points[-1]:
            kept.append(self.points[-1])  # the trail ends at the end-effector
        self.points = kept
        self.trail_step *= 2
        self.drawn = 0
        self.thinned += 1

    def _show(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        if not self.viewer.is_running():
            raise WindowClosed(data.time)
        scene = self.viewer.user_scn
        capsule = mujoco.mjtGeom.mjGEOM_CAPSULE
        for i in range(self.drawn, len(self.points) - 1):
            geom = scene.geoms[i]
            mujoco.mjv_initGeom(
                geom, capsule, np.zeros(3), np.zeros(3), np.eye(3).ravel(), TRAIL_RGBA
            )
            mujoco.mjv_connector(geom, capsule, TRAIL_RADIUS, self.points[i], self.points[i + 1])
        self.drawn = max(0, len(self.points) - 1)
        scene.ngeom = self.drawn
        mujoco.mj_getState(model, data, self.state, INTEGRATION)
        mujoco.mj_setState(self.shown_model, self.shown, self.state, INTEGRATION)
        mujoco.mj_forward(self.shown_model, self.shown)  # contacts and forces, for the viewer
        self.pacer.pace(data.time)
        self.viewer.sync()
        self.syncs += 1


@dataclass(frozen=True)
class ViewSummary:
    """A live run in the viewer.

    Attributes:
        t_simulated: The last step's time [s].
        steps: Physics steps watched.
        syncs: Times the window was updated.
        trail_points: Points of the trail at the end.
        trail_thinned: Times the trail was halved to stay within `MAX_TRAIL`.
        restarts: Times pacing fell `MAX_LAG` behind and started again.
        contact_count: Physics steps with a contact.
        stop: Why the run ended early, or None.
        closed_at: Simulated time at which the window was closed [s], or None.
        wall_s: From the first sync, when pacing starts, to the end [s].
        slept_s: Of it, asleep [s].
    """

    t_simulated: float
    steps: int
    syncs: int
    trail_points: int
    trail_thinned: int
    restarts: int
    contact_count: int
    stop: Stop | None
    closed_at: float | None
    wall_s: float
    slept_s: float


def view_scenario(
    scenario: Scenario,
    speed: float = 1.0,
    t_final: float | None = None,
    launch: Launcher = passive_viewer,
    clock: Callable[[], float] = time.perf_counter,
    sleep: Callable[[float], None] = time.sleep,
) -> ViewSummary:
    """Run `scenario` in dynamic mode, shown live in a viewer, until t_final or the
    window closes.

    Args:
        scenario: What to run (its avoidance variant and law included).
        speed: Simulated seconds per wall-clock second (1: real time).
        t_final: End time [s]; None for the scenario's.
        launch: Opens the viewer on a model and data (MuJoCo's passive viewer).
        clock: Wall-clock time [s].
        sleep: Waits the given wall-clock time [s].

    Returns:
        What was shown and how it was paced.

    Raises:
        NoDisplay: No window can be opened (`sim.outputs.window`).
    """
    t_final = scenario.t_final if t_final is None else t_final
    dynamic = DynamicOptions.sampled(scenario.dt)
    model = build_model(scenario)
    _size_contacts(model)
    place_camera(model, CAMERA, scenario_extent(scenario, t_final), "top", VIEW_ASPECT)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(KEYFRAME).id)
    viewer = launch(model, data)
    try:
        _set_up(viewer, model)
        live = LiveView(viewer, model, data, speed, clock, sleep)
        stop, closed_at = None, None
        try:
            trajectory = simulate_dynamic(
                scenario, scenario.control_law(), t_final, dynamic, observer=live
            )
            stop = trajectory.stop
        except WindowClosed as closed:
            closed_at = closed.t
        started = live.pacer.started
        wall = 0.0 if started is None else clock() - started
    finally:
        viewer.close()
    return ViewSummary(
        t_simulated=live.t,
        steps=live.steps,
        syncs=live.syncs,
        trail_points=len(live.points),
        trail_thinned=live.thinned,
        restarts=live.pacer.restarts,
        contact_count=live.contact_count,
        stop=stop,
        closed_at=closed_at,
        wall_s=wall,
        slept_s=live.pacer.slept,
    )


def _set_up(viewer: Viewer, model: mujoco.MjModel) -> None:
    """Contacts and the target shown; the camera above the plane, where the model's
    camera `workspace` (framed by `view_scenario`) looks down."""
    camera = model.camera(CAMERA)
    with viewer.lock():
        for flag in CONTACT_FLAGS:
            viewer.opt.flags[flag] = 1
        viewer.opt.sitegroup[TARGET_GROUP] = 1
        cam = viewer.cam
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        height = float(camera.pos[2])
        cam.lookat[:] = (camera.pos[0], camera.pos[1], 0.0)
        # The same half-height framed at the viewer's own field of view.
        half = height * math.tan(math.radians(camera.fovy[0]) / 2)
        cam.distance = half / math.tan(math.radians(model.vis.global_.fovy) / 2)
        cam.azimuth, cam.elevation = 90.0, -90.0  # looking down -z, x to the right


def _size_contacts(model: mujoco.MjModel) -> None:
    """Contact points and force arrows sized in metres (see FORCE_SCALE)."""
    model.vis.map.force = FORCE_SCALE * model.stat.meanmass  # MuJoCo divides by meanmass
    scale = model.vis.scale
    size = model.stat.meansize
    scale.forcewidth = FORCE_WIDTH / size
    scale.contactwidth = CONTACT_WIDTH / size
    scale.contactheight = CONTACT_HEIGHT / size
