"""The scene as it is shown: the display model of a scenario and its offscreen renderer.

The renderer draws through the OpenGL backend that MUJOCO_GL names; `sim/__init__.py`
selects EGL (headless) before mujoco is imported, unless the user chose another.
"""

from __future__ import annotations

import os
import warnings

import mujoco

from sim.errors import BackendError, OptionError
from sim.outputs.video.encoder import first_line
from sim.outputs.video.options import RenderOptions
from sim.physics.scene import build_model
from sim.scenario import Scenario

CAMERA = "workspace"  # the fixed camera every frame is taken from
# Visual geom that shows each collision geom (the collision geoms are in a hidden group).
VISUAL_OF = {"link1": "link1_visual", "link2": "link2_visual"}


def render_model(scenario: Scenario, options: RenderOptions) -> mujoco.MjModel:
    """The scenario's scene compiled for display, checked against the requested size.

    It is the same scene the physics runs on (same geoms, bodies and sites, so the
    physics' MjData renders with it); only its lighting differs: toned down, so that the
    walls, lit straight from above and by the headlight, do not burn out to white, and
    without shadows, which nothing in this scene receives (there is no floor under the
    arm) but whose shadow-map pass made each frame take three times as long.

    Raises:
        OptionError: The size exceeds the model's offscreen buffer.
    """
    model = build_model(scenario)
    buffer = (model.vis.global_.offwidth, model.vis.global_.offheight)
    if options.width > buffer[0] or options.height > buffer[1]:
        raise OptionError(
            f"size {options.width}x{options.height} exceeds the model's offscreen buffer "
            f"{buffer[0]}x{buffer[1]} (<visual><global offwidth offheight> in "
            f"{scenario.model_path.name})"
        )
    model.vis.headlight.ambient[:] = 0.3
    model.vis.headlight.diffuse[:] = 0.2
    model.vis.headlight.specular[:] = 0.0
    model.light_diffuse[:] *= 0.6
    model.light_specular[:] = 0.1
    model.light_castshadow[:] = 0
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
