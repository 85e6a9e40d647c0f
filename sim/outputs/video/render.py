"""Rendering a run: the physics loop with the frame-taking observer, the MP4 and stills.

The frames come from the run itself, through `simulate_dynamic`'s observer hook (see
`sim.outputs.video.recorder`), never from a replay of a recorded trajectory.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import mujoco
from tqdm import tqdm

from sim.common import MAX_FRAMES, MAX_T_FINAL, OUTPUT_STEP, require_at_most
from sim.errors import OutputError
from sim.outputs.files import atomic_path, check_writable
from sim.outputs.video.encoder import encoder
from sim.outputs.video.options import Image, RenderOptions, frame_count
from sim.outputs.video.overlay import Painter
from sim.outputs.video.recorder import Recorder
from sim.outputs.video.scene import open_renderer, render_model
from sim.physics.loop import DynamicOptions, simulate_dynamic
from sim.scenario import Scenario


def render_scenario(
    scenario: Scenario,
    out: Path,
    options: RenderOptions | None = None,
    stills: Mapping[float, Path] | None = None,
) -> dict[str, Any]:
    """Render a dynamic run of `scenario` to an MP4 file.

    Args:
        scenario: What to run (its avoidance variant included).
        out: The .mp4 path; written atomically (an interrupted render leaves none).
        options: Frame rate, size, speed, end time and progress bar.
        stills: PNG paths of frames to keep as images, by simulated time [s]; each gets
            the frame nearest that time, exactly as it went to the encoder.

    Returns:
        path, frames, size [px], fps [1/s], speed, t_simulated [s], contact_count (active
        contacts over all steps, as in the run report), contact_frames (frames showing a
        contact), stop (why the run ended early, or None), wall_s (wall-clock time of the
        whole loop, physics included) and frames_s (of taking the frames: rendering,
        painting, encoding, the encoder's flush) [s].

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
) -> dict[str, Any]:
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
    check_writable(out)
    if out.suffix.lower() != ".mp4":
        raise OutputError(f"output {out} must end in .mp4")
    t_final = scenario.t_final if options.t_final is None else options.t_final
    # The trajectory is only summarised: sample it about every OUTPUT_STEP, on the step grid.
    dynamic = DynamicOptions(
        dt=scenario.dt, output_step=scenario.dt * max(1, round(OUTPUT_STEP / scenario.dt))
    )
    t_end = round(t_final / dynamic.dt) * dynamic.dt
    require_at_most("t_final", t_final, MAX_T_FINAL, "s")
    frames = t_end * options.fps / options.speed
    require_at_most("t_final x fps / speed", frames, MAX_FRAMES, "frames")
    n_frames = frame_count(t_end, options.fps, options.speed, dynamic.dt)
    still_frames = {}
    for t, path in (stills or {}).items():
        path = Path(path)
        check_writable(path)
        if path.suffix.lower() != ".png" or not 0 <= t <= t_end:
            raise OutputError(f"still {path} at t = {t} s: must be a .png within 0..{t_end:g} s")
        still_frames[min(n_frames - 1, round(t * options.fps / options.speed))] = path
    owned = renderer is None
    if renderer is None:
        renderer = open_renderer(render_model(scenario, options), options.width, options.height)
    try:
        painter = Painter(renderer, scenario)
        bar = tqdm(total=n_frames, unit="frame", desc=scenario.name, disable=options.quiet)
        with bar, atomic_path(out) as tmp:
            with encoder(tmp, options) as writer:
                recorder = Recorder(
                    painter, writer, scenario, options, n_frames, bar, snapshots, still_frames
                )
                start = time.perf_counter()
                trajectory = simulate_dynamic(
                    scenario, scenario.control_law(), t_final, dynamic, observer=recorder
                )
                flush = time.perf_counter()
            end = time.perf_counter()  # the encoder has finished the file
    finally:
        if owned:
            renderer.close()
    _write_stills(recorder.still_images)
    return {
        "path": str(out),
        "frames": recorder.frames,
        "size": [options.width, options.height],
        "fps": options.fps,
        "speed": options.speed,
        "t_simulated": float(trajectory.t[-1]),
        "contact_count": len(trajectory.contacts),
        "contact_frames": recorder.contact_frames,
        "stop": None if trajectory.stop is None else str(trajectory.stop),
        "wall_s": end - start,
        "frames_s": recorder.frame_s + end - flush,
    }


def _write_stills(images: dict[Path, Image]) -> None:
    """Write each image to its PNG path, atomically."""
    import mediapy

    for path, image in images.items():
        with atomic_path(path) as tmp:
            mediapy.write_image(tmp, image)
