"""Headless MP4 renders of dynamic runs: `python -m sim render SCENARIO` (`sim.cli.render`).

The physics is `sim.physics.loop.simulate_dynamic`; this package only watches it through
the observer hook. Whenever simulated time crosses the next frame time i * speed / fps,
the observer renders the scene from the fixed camera `workspace` (offscreen, through EGL,
which `sim/__init__.py` selects before mujoco is imported), turns the geoms in contact
red, paints the end-effector's trail, a ring around the target and a text box (time,
distance to the target, contacts) onto the image, and pipes it to ffmpeg (H.264,
yuv420p). The ffmpeg program is the one the `imageio-ffmpeg` wheel ships.

Modules:
    options: `RenderOptions`, their limits, and the frame count of a run.
    encoder: ffmpeg and mediapy set up, and the encoder fed from a thread.
    scene: The scene model for display and the offscreen renderer.
    overlay: Camera projection, pixel layers, the text box, and the painter of a frame.
    recorder: The observer that takes the frames at the video's rate.
    render: `render_scenario`: the run, the MP4 and stills.
    bench: `bench_render`, the pipeline against bare renders.
    preview: `write_preview`, a rendered MP4 as the README's small looping GIF.
"""

from sim.outputs.video.bench import bench_render
from sim.outputs.video.encoder import use_project_ffmpeg
from sim.outputs.video.options import RenderOptions, frame_count
from sim.outputs.video.render import render_scenario

__all__ = ["RenderOptions", "bench_render", "frame_count", "render_scenario", "use_project_ffmpeg"]
