"""Rendering a run: the physics loop with the frame-taking observer, the MP4 and stills.

The frames come from the run itself, through `simulate_dynamic`'s observer hook (see
`sim.outputs.video.recorder`), never from a replay of a recorded trajectory.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from tqdm import tqdm

from sim.choices import Array
from sim.errors import OutputError
from sim.limits import MAX_FRAMES, MAX_T_FINAL
from sim.outputs.files import atomic_path, check_writable
from sim.outputs.video.encoder import encoder
from sim.outputs.video.ghost import Ghost, reach_points
from sim.outputs.video.options import Image, RenderOptions, frame_count
from sim.outputs.video.overlay import Painter
from sim.outputs.video.recorder import Recorder, Sink
from sim.outputs.video.scene import open_renderer, render_model
from sim.physics.loop import DynamicOptions, simulate_dynamic
from sim.physics.stress import Stress
from sim.scenario import Scenario
from sim.stop import Stop
from sim.trajectory import Trajectory
from sim.value_checks import require_at_most


def render_scenario(
    scenario: Scenario,
    out: Path,
    options: RenderOptions | None = None,
    stills: Mapping[float, Path] | None = None,
) -> VideoSummary:
    """Render a dynamic run of `scenario` to an MP4 file.

    Args:
        scenario: What to run (its avoidance variant included).
        out: The .mp4 path; written atomically (an interrupted render leaves none).
        options: Frame rate, size, speed, end time and progress bar.
        stills: PNG paths of frames to keep as images, by simulated time [s]; each gets
            the frame nearest that time, exactly as it went to the encoder.

    Returns:
        What the video shows and what it took; its ghost offset is, per frame, the
        largest image distance between the ghost's and the arm's joints (between links)
        or end-effectors.

    Raises:
        OptionError: A size beyond the model's offscreen buffer.
        OutputError: An output path that cannot be written, or of the wrong kind.
        BackendError: No GL context, or ffmpeg failing.
    """
    return render_run(scenario, Path(out), options or RenderOptions(), stills=stills)


def render_run(
    scenario: Scenario,
    out: Path,
    options: RenderOptions,
    renderer: mujoco.Renderer | None = None,
    snapshots: list[mujoco.MjData] | None = None,
    stills: Mapping[float, Path] | None = None,
) -> VideoSummary:
    """`render_scenario`, on a renderer of the caller's if given, keeping MjData if asked.

    Args:
        scenario: What to run.
        out: The .mp4 path.
        options: Frame rate, size, speed, end time and progress bar.
        renderer: An open renderer of `render_model(scenario, options)` at the options'
            size, left open; None to open one and close it at the end.
        snapshots: Where to append a copy of MjData at each frame, or None.
        stills: As in `render_scenario`.

    Returns:
        The summary `render_scenario` returns.
    """
    check_mp4(out)
    plan = Plan.of(scenario, options)
    still_frames = {}
    for t, path in (stills or {}).items():
        path = Path(path)
        check_writable(path)
        if path.suffix.lower() != ".png" or not 0 <= t <= plan.t_end:
            raise OutputError(
                f"still {path} at t = {t} s: must be a .png within 0..{plan.t_end:g} s"
            )
        still_frames[min(plan.n_frames - 1, round(t * options.fps / options.speed))] = path
    with atomic_path(out) as tmp:
        with encoder(tmp, options) as writer:
            take = film(scenario, options, plan, writer, renderer, snapshots, still_frames)
            flush = time.perf_counter()
        end = time.perf_counter()  # the encoder has finished the file
    _write_stills(take.recorder.still_images)
    return take.summary(out, options, end - flush)


def check_mp4(out: Path) -> None:
    """An output path a video can be written to: writable, ending in .mp4.

    Raises:
        OutputError: It cannot be written, or is of the wrong kind.
    """
    check_writable(out)
    if out.suffix.lower() != ".mp4":
        raise OutputError(f"output {out} must end in .mp4")


@dataclass(frozen=True)
class Plan:
    """The frames of a run's video.

    Attributes:
        t_final: End of the run [s].
        t_end: t_final on the physics step grid [s].
        n_frames: Frames the video has if the run reaches t_end.
        dynamic: The physics loop's options (its trajectory is only summarised: sampled
            about every OUTPUT_STEP, on the step grid).
    """

    t_final: float
    t_end: float
    n_frames: int
    dynamic: DynamicOptions

    @classmethod
    def of(cls, scenario: Scenario, options: RenderOptions) -> Plan:
        """The plan of `scenario` under `options`, its length checked against the limits."""
        t_final = options.end_of(scenario)
        stress = Stress(torque_limit=options.torque_limit).for_joints(scenario.geometry.joints)
        dynamic = DynamicOptions.sampled(scenario.dt, stress)
        t_end = round(t_final / dynamic.dt) * dynamic.dt
        require_at_most("t_final", t_final, MAX_T_FINAL, "s")
        frames = t_end * options.fps / options.speed
        require_at_most("t_final x fps / speed", frames, MAX_FRAMES, "frames")
        n_frames = frame_count(t_end, options.fps, options.speed, dynamic.dt)
        return cls(t_final, t_end, n_frames, dynamic)


@dataclass(frozen=True)
class Take:
    """A run filmed: its observer (frames, contacts, ghost offsets) and its trajectory.

    Attributes:
        recorder: The observer that took the frames.
        trajectory: The run.
        wall_s: Wall-clock time of the whole loop, physics and frames [s].
        ghost: Whether a kinematic ghost was drawn.
    """

    recorder: Recorder
    trajectory: Trajectory
    wall_s: float
    ghost: bool

    def summary(self, out: Path, options: RenderOptions, flush_s: float) -> VideoSummary:
        """What `render_scenario` returns; `flush_s` the encoder's flush after the loop [s]."""
        trajectory, recorder = self.trajectory, self.recorder
        return VideoSummary(
            path=out,
            frames=recorder.frames,
            size=(options.width, options.height),
            fps=options.fps,
            speed=options.speed,
            t_simulated=float(trajectory.t[-1]),
            contact_count=len(trajectory.contacts),
            contact_frames=recorder.contact_frames,
            contact_intervals=[(e.start, e.end) for e in trajectory.contact_episodes],
            stop=trajectory.stop,
            wall_s=self.wall_s + flush_s,
            frames_s=recorder.frame_s + flush_s,
            ghost_offset_px=recorder.ghost_px if self.ghost else None,
        )


@dataclass(frozen=True)
class VideoSummary:
    """A rendered video: what it shows and what it took.

    Attributes:
        path: The MP4.
        frames: Frames written.
        size: (width, height) [px].
        fps: Frame rate [1/s].
        speed: Simulated seconds per video second.
        t_simulated: Where the run ended [s].
        contact_count: Physics steps with a contact.
        contact_frames: Frames that show one.
        contact_intervals: (start, end) of each contact episode [s].
        stop: Why the run stopped early, or None.
        wall_s: Wall-clock time of the loop, physics and frames, and the encoder's flush [s].
        frames_s: Of that, the frames' share: render, trail, text, encoding [s].
        ghost_offset_px: Per frame, how far the kinematic ghost is from the arm [px]; None
            without a ghost.
    """

    path: Path
    frames: int
    size: tuple[int, int]
    fps: float
    speed: float
    t_simulated: float
    contact_count: int
    contact_frames: int
    contact_intervals: list[tuple[float, float]]
    stop: Stop | None
    wall_s: float
    frames_s: float
    ghost_offset_px: list[float] | None


def film(
    scenario: Scenario,
    options: RenderOptions,
    plan: Plan,
    sink: Sink,
    renderer: mujoco.Renderer | None = None,
    snapshots: list[mujoco.MjData] | None = None,
    stills: dict[int, Path] | None = None,
    reached: Array | None = None,
) -> Take:
    """Run `scenario` on MuJoCo with the frame-taking observer, frames to `sink`.

    Args:
        scenario: What to run.
        options: Frame rate, size, speed, camera, ghost and progress bar.
        plan: The frames to take (`Plan.of(scenario, options)`).
        sink: Takes each frame (`add_image`), the encoder or a side-by-side panel.
        renderer: An open renderer of `render_model(scenario, options)` at the options'
            size, left open; None to open one and close it at the end.
        snapshots: Where to append a copy of MjData at each frame, or None.
        stills: PNG paths of frames to keep as images, by frame index.
        reached: Link ends (m, 2) [m] the camera frames when the scenario has no
            rectangle; None to take them from a first run of the scenario (and ghost).
    """
    ghost = (
        Ghost.of(scenario, plan.t_final, options.speed / options.fps) if options.ghost else None
    )
    owned = renderer is None
    if renderer is None:
        if reached is None and scenario.rectangle is None:
            reached = reach_of(scenario, plan, ghost)
        model = render_model(scenario, options, reached)
        renderer = open_renderer(model, options.width, options.height)
    try:
        painter = Painter(renderer, scenario, ghost)
        # Drawn only on a terminal (None), and cleared when it closes, an error too.
        bar = tqdm(
            total=plan.n_frames,
            unit="frame",
            desc=scenario.name,
            disable=options.quiet or None,
            leave=False,
        )
        with bar:
            recorder = Recorder(
                painter, sink, scenario, options, plan.n_frames, bar, snapshots, stills or {}
            )
            start = time.perf_counter()
            trajectory = simulate_dynamic(
                scenario, scenario.control_law(), plan.t_final, plan.dynamic, observer=recorder
            )
            wall = time.perf_counter() - start
    finally:
        if owned:
            renderer.close()
    return Take(recorder, trajectory, wall, ghost is not None)


def reach_of(scenario: Scenario, plan: Plan, ghost: Ghost | None) -> Array:
    """The far end of every link (m, 2) [m] over a run of `scenario` made first, without
    frames, and of its ghost: the reach a camera must frame (the frames then come from
    the rendered run itself)."""
    tr = simulate_dynamic(scenario, scenario.control_law(), plan.t_final, plan.dynamic)
    points = reach_points(scenario.geometry, tr.q)
    return points if ghost is None else np.concatenate((points, ghost.reached()))


def _write_stills(images: dict[Path, Image]) -> None:
    """Write each image to its PNG path, atomically."""
    import mediapy

    for path, image in images.items():
        with atomic_path(path) as tmp:
            mediapy.write_image(tmp, image)
