"""The scene as it is shown: the display model of a scenario and its offscreen renderer.

The renderer draws through the OpenGL backend that MUJOCO_GL names; `sim/__init__.py`
selects EGL (headless) before mujoco is imported, unless the user chose another.
"""

from __future__ import annotations

import os
import warnings

import mujoco

from sim.choices import Array
from sim.errors import BackendError, OptionError
from sim.outputs.video.encoder import first_line
from sim.outputs.video.framing import place_camera, scenario_extent
from sim.outputs.video.options import RenderOptions, hud_width
from sim.physics.scene import build_model
from sim.scenario import Scenario

CAMERA = "workspace"  # the fixed camera every frame is taken from
# A collision geom linkK (in a hidden group) is shown by its visual twin linkK_visual.
VISUAL_SUFFIX = "_visual"
HUD_GAP = 4  # [px] between the text box and what the camera frames
MAX_RESERVED = 0.4  # of the width: in a narrow frame the box covers the scene instead


def shown_geom(geom_ids: dict[str, int], name: str) -> int:
    """The id of the geom that shows geom `name` in a frame: its visual twin where it has
    one (every link, of any arm), else itself (the walls and the housing are visible)."""
    return geom_ids.get(name + VISUAL_SUFFIX, geom_ids[name])


def render_model(
    scenario: Scenario, options: RenderOptions, reached: Array | None = None
) -> mujoco.MjModel:
    """The scenario's scene compiled for display, its camera framing the run.

    It is the same scene the physics runs on (same geoms, bodies and sites, so the
    physics' MjData renders with it, its moving obstacles where the physics put them); only
    the camera `CAMERA` moves, to frame the rectangle or, without one, the link ends
    `reached` (m, 2) [m] of the runs shown, and every obstacle's path up to the options' end
    time (`sim.outputs.video.framing`), and shadows are off: the software renderer's
    shadow-map pass costs more than the rest of the frame.

    Raises:
        OptionError: The size exceeds the model's offscreen buffer.
    """
    model = build_model(scenario)
    buffer = (model.vis.global_.offwidth, model.vis.global_.offheight)
    if options.width > buffer[0] or options.height > buffer[1]:
        raise OptionError(
            f"size {options.width}x{options.height} exceeds the model's offscreen buffer "
            f"{buffer[0]}x{buffer[1]} (<visual><global offwidth offheight> in "
            f"{scenario.model_label})"
        )
    model.light_castshadow[:] = 0
    extent = scenario_extent(scenario, options.end_of(scenario), reached)
    reserved = (hud_width(options.height) + HUD_GAP) / options.width
    aspect = options.width / options.height
    place_camera(model, CAMERA, extent, options.camera, aspect, min(reserved, MAX_RESERVED))
    return model


def open_renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    """An offscreen renderer of `width` x `height` [px].

    Raises:
        BackendError: No OpenGL context can be made (one line, with a backend to try).
    """
    try:
        with warnings.catch_warnings():  # GLFW warns before failing: the error says it all
            warnings.simplefilter("ignore")
            return mujoco.Renderer(model, height=height, width=width)
    except Exception as err:  # the GL backends raise ImportError, RuntimeError, GLError...
        backend = os.environ.get("MUJOCO_GL", "")
        detail = first_line(err)
        if backend.lower() == "egl":
            message = f"cannot create an EGL context for rendering ({detail}); "
            message += "try MUJOCO_GL=osmesa"
        else:
            message = (
                f"cannot create an OpenGL context for rendering with "
                f"MUJOCO_GL={backend or '(unset)'} ({detail}); try MUJOCO_GL=egl or osmesa"
            )
        raise BackendError(message) from None


def fixed_camera(model: mujoco.MjModel) -> mujoco.MjvCamera:
    """The camera `CAMERA` of `model`, to pass to `mujoco.Renderer.update_scene`."""
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
    camera.fixedcamid = model.camera(CAMERA).id
    return camera
