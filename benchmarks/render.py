"""The render benchmark: the pipeline's frame rate against bare MuJoCo renders."""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from benchmarks.results import RenderBench
from sim.outputs.video.options import RenderOptions
from sim.outputs.video.render import render_run
from sim.outputs.video.scene import fixed_camera, open_renderer, render_model
from sim.scenario import Scenario


def bench_render(
    scenario: Scenario, frames: int = 60, width: int = 640, height: int = 480, repeats: int = 3
) -> RenderBench:
    """Frames per second of the render pipeline against bare renders of the same frames.

    The pipeline renders a run and keeps a copy of MjData at each frame (not timed); the
    bare pass renders those copies with `mujoco.Renderer` alone (update_scene and render
    into one preallocated image). Both use the same renderer, warmed up first, in this
    process, and alternate `repeats` times; the fastest pass of each kind counts, as
    other work on the machine only ever slows a pass down.

    Args:
        scenario: What to run.
        frames: Frames of each pass (a run of (frames - 1) / 30 s at 30 fps).
        width: Frame width [px], even.
        height: Frame height [px], even.
        repeats: Passes of each kind.

    Returns:
        The rates and their ratios; with the simulation between frames counted too, the
        wall-clock rate of `python -m sim render`.
    """
    fps = 30.0
    options = RenderOptions(
        fps=fps, width=width, height=height, t_final=(frames - 1) / fps, quiet=True
    )
    model = render_model(scenario, options)
    renderer = open_renderer(model, width, height)
    try:
        camera = fixed_camera(model)
        image = np.empty((height, width, 3), np.uint8)
        warm = mujoco.MjData(model)
        mujoco.mj_forward(model, warm)
        for _ in range(3):  # the first renders compile shaders and fill caches
            renderer.update_scene(warm, camera=camera)
            renderer.render(out=image)
        pipeline, whole, bare = math.inf, math.inf, math.inf
        with tempfile.TemporaryDirectory() as folder:
            for _ in range(max(1, repeats)):
                snapshots: list[mujoco.MjData] = []
                out = Path(folder) / "bench.mp4"
                summary = render_run(scenario, out, options, renderer, snapshots)
                pipeline = min(pipeline, summary.frames_s)
                whole = min(whole, summary.wall_s)
                start = time.perf_counter()
                for data in snapshots:
                    renderer.update_scene(data, camera=camera)
                    renderer.render(out=image)
                bare = min(bare, time.perf_counter() - start)
    finally:
        renderer.close()
    n = len(snapshots)
    return RenderBench(
        frames=n,
        width=width,
        height=height,
        bare_fps=n / bare,
        pipeline_fps=n / pipeline,
        ratio=pipeline / bare,
        with_physics_fps=n / whole,
        with_physics_ratio=whole / bare,
    )
