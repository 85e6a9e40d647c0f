"""The scene as the browser viewer draws it (`static/viewer.js`): the model's visible
geoms, which of them move, the camera, and the poses of those that move.

One description serves the live viewer (`sim.outputs.web.live`), which sends the poses
MuJoCo has at each shown step, and the replays (`sim.outputs.web.replay`), which put a
finished run's samples into the same model. A geom is drawn as MuJoCo defines it: a
type, a size (MuJoCo's: half-extents of a box, radius and half-length of a capsule or a
cylinder along its local z), a colour (its material's where it has one), and a pose,
world position [m] and quaternion (w, x, y, z). The ghost, the kinematic arm beside the
physics arm, is one capsule per link and a sphere at each joint between two
(`sim.outputs.video.ghost`), posed from the kinematic run's joint angles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from controller.types import IndexArray
from sim.arm_mjcf import TARGET_SITE
from sim.choices import Array
from sim.json_document import SKIP
from sim.outputs.video.framing import place_camera, scenario_extent
from sim.outputs.video.ghost import GHOST_RGBA, Ghost
from sim.physics.scene import build_model
from sim.scenario import Scenario

CAMERA = "workspace"  # the scene's camera, framed as the videos' top view
ASPECT = 16 / 10  # width / height the first view is framed for: a browser window
# The page's controls take the bottom of the window: the first view frames from further
# off (ROOM) and raises the framed box by CONTROLS of the view's half-height.
ROOM, CONTROLS = 1.2, 0.12
SHOWN_GROUP = 2  # the geom group MuJoCo's scenes draw (the links' collision twins are 3)
DECIMALS = 5  # of positions [m] and quaternions: 10 um, far below a pixel of any view
# The geom types the page draws, by the model's integers: MuJoCo's own names, lower case
# and without the prefix ("capsule" for mjGEOM_CAPSULE).
DRAWN = ("PLANE", "SPHERE", "CAPSULE", "ELLIPSOID", "CYLINDER", "BOX")
TYPES = {int(getattr(mujoco.mjtGeom, f"mjGEOM_{name}")): name.lower() for name in DRAWN}


@dataclass(frozen=True)
class Geom:
    """One geom as the page draws it.

    Attributes:
        name: The model's name for it ("link1_visual", "shelf"), or "ghost_..." .
        type: "box", "capsule", "cylinder", "sphere", "ellipsoid" or "plane".
        size: MuJoCo's size of that type (3,) [m].
        rgba: Colour and opacity, each in [0, 1].
        pos: Where it is at t = 0 [m].
        quat: Its orientation at t = 0, (w, x, y, z).
        moving: Whether each frame carries its pose.
    """

    name: str
    type: str
    size: tuple[float, ...]
    rgba: tuple[float, ...]
    pos: tuple[float, ...]
    quat: tuple[float, ...]
    moving: bool


@dataclass(frozen=True)
class View:
    """The orbit camera the page starts with: MuJoCo's free camera's parameters.

    Attributes:
        lookat: The point it looks at [m].
        distance: From it [m].
        azimuth: About z [deg]; 90 with elevation -90 looks down with x to the right.
        elevation: Above the plane [deg]; -90 looks straight down.
        fovy: Vertical field of view [deg].
    """

    lookat: tuple[float, float, float]
    distance: float
    azimuth: float
    elevation: float
    fovy: float


@dataclass(frozen=True)
class SceneLayout:
    """What the page draws, but the poses: the geoms, which move and in what order, which
    of them is the ghost, the target and the first view.

    Attributes:
        geoms: Every geom drawn.
        moving: The indices in `geoms` of those whose poses a frame carries, in order.
        ghost: The indices of the ghost's geoms.
        target: The target [m].
        camera: The first view.
        shown: The model's ids of the moving geoms that are the model's (the rest of
            `moving` is the ghost), in order; not written.
    """

    geoms: tuple[Geom, ...]
    moving: tuple[int, ...]
    ghost: tuple[int, ...]
    target: tuple[float, float, float]
    camera: View
    shown: tuple[int, ...] = field(default=(), metadata=SKIP)


def scene_model(scenario: Scenario, t_end: float) -> mujoco.MjModel:
    """The scenario's scene (the physics' own model), its camera framing the run to
    t_end [s] from above as the videos' top view does."""
    model = build_model(scenario)
    place_camera(model, CAMERA, scenario_extent(scenario, t_end), "top", ASPECT)
    return model


def scene_layout(model: mujoco.MjModel, ghost: Ghost | None) -> SceneLayout:
    """The layout of `model` (`scene_model`), with the ghost's geoms after the model's
    where there is one."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    geoms: list[Geom] = []
    moving: list[int] = []
    shown: list[int] = []
    for i in range(model.ngeom):
        kind = TYPES.get(int(model.geom_type[i]))
        if model.geom_group[i] != SHOWN_GROUP or kind is None:
            continue
        body = model.geom_bodyid[i]
        moves = bool(model.body_weldid[body] != 0 or model.body_mocapid[body] >= 0)
        if moves:
            moving.append(len(geoms))
            shown.append(i)
        material = model.geom_matid[i]
        rgba = model.mat_rgba[material] if material >= 0 else model.geom_rgba[i]
        pose = rounded(geom_poses(data, np.array([i], np.intp))[0])
        pos, quat = _floats(pose[:3]), _floats(pose[3:])
        geoms.append(
            Geom(
                model.geom(i).name,
                kind,
                _floats(model.geom_size[i]),
                _floats(np.round(rgba.astype(np.float64), 4)),
                pos,
                quat,
                moves,
            )
        )
    ghost_ids = []
    if ghost is not None:
        for name, kind, size in ghost_geoms(ghost):
            ghost_ids.append(len(geoms))
            moving.append(len(geoms))
            zero = (0.0, 0.0, 0.0)
            geoms.append(
                Geom(
                    name,
                    kind,
                    size,
                    _floats(np.round(GHOST_RGBA.astype(np.float64), 4)),
                    zero,
                    (1.0, *zero),
                    True,
                )
            )
    target = data.site_xpos[model.site(TARGET_SITE).id]
    return SceneLayout(
        tuple(geoms),
        tuple(moving),
        tuple(ghost_ids),
        (float(target[0]), float(target[1]), float(target[2])),
        _view(model),
        tuple(shown),
    )


def ghost_geoms(ghost: Ghost) -> list[tuple[str, str, tuple[float, ...]]]:
    """The ghost's geoms, (name, type, size), from its pieces (`Ghost.pieces`): a capsule
    per link (its radius and half its span, `Ghost.spans`), then a sphere per joint
    between two links."""
    geoms: list[tuple[str, str, tuple[float, ...]]] = []
    for k, (kind, width, _, _) in enumerate(ghost.pieces(0.0)):
        if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            geoms.append((f"ghost_link{k + 1}", "capsule", (width, 0.5 * ghost.spans[k], 0.0)))
        else:
            joint = k - ghost.geometry.joints + 2
            geoms.append((f"ghost_joint{joint}", "sphere", (width, 0.0, 0.0)))
    return geoms


def model_poses(data: mujoco.MjData, layout: SceneLayout) -> Array:
    """The poses of the layout's moving model geoms in `data` (`geom_poses`)."""
    return geom_poses(data, np.array(layout.shown, np.intp))


def geom_poses(data: mujoco.MjData, ids: IndexArray) -> Array:
    """The poses of geoms `ids` in `data` (after its kinematics), (g, 7): position [m]
    and quaternion (w, x, y, z) each."""
    poses = np.empty((ids.size, 7))
    poses[:, :3] = data.geom_xpos[ids]
    for row, i in zip(poses, ids, strict=True):
        mujoco.mju_mat2Quat(row[3:], data.geom_xmat[i])
    return poses


def ghost_poses(ghost: Ghost, t: float) -> Array:
    """The poses of `ghost_geoms` at time t [s], (g, 7): each piece's midpoint, a
    capsule's axis (its local z) turned onto its link."""
    poses = []
    for kind, _, start, end in ghost.pieces(t):
        turn = np.array([1.0, 0.0, 0.0, 0.0])
        if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            direction = end - start
            # A quarter turn about y lays z along x, then the link's angle about z.
            angle = math.atan2(direction[1], direction[0])
            mujoco.mju_mulQuat(turn, _about_z(angle), _QUARTER_Y)
        poses.append([*(0.5 * (start + end)), *turn])
    return np.array(poses).reshape(-1, 7)


_QUARTER_Y = np.array([math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0])


def _about_z(angle: float) -> Array:
    return np.array([math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)])


def rounded(poses: Array) -> Array:
    """Poses to `DECIMALS`, what the page needs: a third of the bytes of full digits."""
    return np.round(poses, DECIMALS) + 0.0  # + 0.0: no "-0.0" in the file


def _floats(values: np.ndarray) -> tuple[float, ...]:
    return tuple(float(v) for v in values)


def _view(model: mujoco.MjModel) -> View:
    """The model's framed top camera as the page's orbit camera: above its (x, y),
    looking down with x to the right, from `ROOM` times its height and with what it
    frames raised into the part of the window above the page's controls."""
    cam = model.camera(CAMERA)
    x, y, height = (float(v) for v in cam.pos)
    fovy = float(cam.fovy[0])
    distance = ROOM * height
    half = distance * math.tan(math.radians(fovy) / 2)  # of the view's height [m]
    return View((x, y - CONTROLS * half, 0.0), distance, 90.0, -90.0, fovy)
