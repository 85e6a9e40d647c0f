"""Headless MP4 renders of dynamic runs: `python -m sim render SCENARIO` (`sim.cli.render`).

The physics is `sim.physics.loop.simulate_dynamic`; this package only watches it through
the observer hook. Whenever simulated time crosses the next frame time i * speed / fps,
the observer renders the scene from the camera `workspace`, placed to frame the run
(offscreen, through EGL, which `sim/__init__.py` selects before mujoco is imported),
with the kinematic ghost if asked, turns the geoms in contact red, paints the
end-effector's trail, a ring around the target and a text box (name, time, distance to
the target, clearance, torques, contacts) onto the image, and pipes it to ffmpeg (H.264,
yuv420p). The ffmpeg program is the one the `imageio-ffmpeg` wheel ships.

Modules:
    options: `RenderOptions`, their limits, the text box's size, the frame count.
    encoder: ffmpeg and mediapy set up, and the encoder fed from a thread.
    framing: What the camera frames and from where (top or perspective).
    scene: The scene model for display and the offscreen renderer.
    ghost: The kinematic solution as a translucent arm.
    overlay: Camera projection, pixel layers, the text box, and the painter of a frame.
    recorder: The observer that takes the frames at the video's rate.
    render: `render_scenario`: the run, the MP4 and stills (`film`: one run filmed).
    side_by_side: `render_side_by_side`, two runs in one video with one clock.
    preview: `write_preview`, a rendered MP4 as the README's small looping GIF.
"""

from sim.outputs.video.encoder import use_project_ffmpeg
from sim.outputs.video.options import RenderOptions, frame_count
from sim.outputs.video.render import render_scenario

__all__ = ["RenderOptions", "frame_count", "render_scenario", "use_project_ffmpeg"]
