"""The MuJoCo scene of a scenario: its arm MJCF plus walls, obstacles, target and initial
state.

An obstacle is the geom of its footprint (`controller.obstacles`) in the obstacle class,
spanning the plane of motion as the walls do (half-depth `WALL_DEPTH` along z): a circle
is a cylinder with its axis along z, a rectangle a box turned about z. A fixed one is on
a body of its name; a moving one on a mocap body, which the physics loop puts where its
path is, turned to its angle, before every step (`sim.physics.compiled.advance`).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from controller.obstacles import CircleFootprint, Footprint, Obstacle
from sim.arm_mjcf import HOUSING_GEOM, TARGET_SITE, link_geom
from sim.errors import ModelError
from sim.mujoco_messages import one_line
from sim.scenario import Scenario

WALL_THICKNESS = 0.1  # [m], boxes just outside the rectangle
WALL_DEPTH = 0.2  # half-extent along z [m], well beyond the links' radius
CLEARANCE_CUTOFF = 20.0  # distance sensors report min(distance, cutoff) [m]
KEYFRAME = "initial"
OBSTACLE_RGBA = (0.72, 0.6, 0.45, 1.0)  # the walls' colour: every obstacle looks alike
MOVING_RGBA = (0.8, 0.35, 0.3, 1.0)


def wall_boxes(a: float, b: float) -> dict[str, tuple[tuple[float, float], tuple[float, float]]]:
    """Centre (x, y) and half-sizes (x, y) of the four wall boxes around 0<x<a, 0<y<b."""
    t = WALL_THICKNESS / 2
    return {
        "left_wall": ((-t, b / 2), (t, b / 2 + 2 * t)),
        "right_wall": ((a + t, b / 2), (t, b / 2 + 2 * t)),
        "floor": ((a / 2, -t), (a / 2 + 2 * t, t)),
        "roof": ((a / 2, b + t), (a / 2 + 2 * t, t)),
    }


def build_spec(scenario: Scenario) -> mujoco.MjSpec:
    """The scenario's scene as an editable spec (see `build_model`)."""
    spec = scenario.arm_spec()
    spec.option.timestep = scenario.dt
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    spec.option.gravity = [0.0, -9.81 if scenario.gravity else 0.0, 0.0]
    spec.site(TARGET_SITE).pos = [scenario.target.x, scenario.target.y, 0.0]
    obstacle = spec.find_default("obstacle")
    if scenario.rectangle is not None:
        for name, (centre, half) in wall_boxes(scenario.rectangle.a, scenario.rectangle.b).items():
            body = spec.worldbody.add_body(name=name, pos=[centre[0], centre[1], 0.0])
            body.add_geom(
                name=name,
                default=obstacle,
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[half[0], half[1], WALL_DEPTH],
                rgba=[0.72, 0.6, 0.45, 1.0],
                group=2,
            )
    for item in scenario.obstacles:
        _add_obstacle(spec, item, obstacle)
    for arm_geom, other_geom in [
        *arm_obstacle_pairs(scenario),
        *crossing_pairs(spec, scenario.arm.link_geoms),
    ]:
        spec.add_sensor(
            name=f"{arm_geom}|{other_geom}",
            type=mujoco.mjtSensor.mjSENS_GEOMDIST,
            objtype=mujoco.mjtObj.mjOBJ_GEOM,
            objname=arm_geom,
            reftype=mujoco.mjtObj.mjOBJ_GEOM,
            refname=other_geom,
            cutoff=CLEARANCE_CUTOFF,
        )
    extent = _view_extent(scenario)
    spec.worldbody.add_camera(
        name="workspace",
        pos=[extent[0], extent[1], 4.0 * extent[2]],
        fovy=2 * np.degrees(np.arctan(1.2 / 4.0)),
    )
    spec.add_key(name=KEYFRAME, qpos=list(scenario.theta0), qvel=list(scenario.omega0))
    return spec


def _add_obstacle(spec: mujoco.MjSpec, obstacle: Obstacle, default: mujoco.MjsDefault) -> None:
    """The obstacle's geom where it is at t = 0, on a mocap body if it moves."""
    shape = obstacle.footprint(0.0)
    x, y = (float(v) for v in shape.centre)
    body = spec.worldbody.add_body(name=obstacle.name, pos=[x, y, 0.0], mocap=obstacle.moving)
    kind, size = _geom(shape)
    if not isinstance(shape, CircleFootprint):  # a circle looks the same at any angle
        half = 0.5 * float(shape.angle)
        body.quat = [math.cos(half), 0.0, 0.0, math.sin(half)]
    body.add_geom(
        name=obstacle.name,
        default=default,
        type=kind,
        size=size,
        rgba=list(MOVING_RGBA if obstacle.moving else OBSTACLE_RGBA),
        group=2,
    )


def _geom(shape: Footprint) -> tuple[mujoco.mjtGeom, list[float]]:
    """The MuJoCo geom type and size of a footprint spanning the plane of motion."""
    if isinstance(shape, CircleFootprint):
        return mujoco.mjtGeom.mjGEOM_CYLINDER, [shape.radius, WALL_DEPTH, 0.0]
    return mujoco.mjtGeom.mjGEOM_BOX, [shape.half[0], shape.half[1], WALL_DEPTH]


def _view_extent(scenario: Scenario) -> tuple[float, float, float]:
    """Centre (x, y) and half-height of the region a fixed camera should frame [m]."""
    if scenario.rectangle is not None:
        a, b = scenario.rectangle.a, scenario.rectangle.b
        return a / 2, b / 2, max(b, a * 3 / 4) / 2
    reach = scenario.geometry.reach
    return 0.0, 0.0, reach


def obstacle_names(scenario: Scenario) -> tuple[str, ...]:
    """Obstacle geoms of the scene: the walls, if any, the obstacles and the shoulder
    housing."""
    walls = tuple(wall_boxes(1.0, 1.0)) if scenario.rectangle is not None else ()
    return (*walls, *(o.name for o in scenario.obstacles), HOUSING_GEOM)


def arm_obstacle_pairs(scenario: Scenario) -> list[tuple[str, str]]:
    """(arm geom, obstacle geom) pairs that can collide, for every link.

    Link 1 is mounted in the housing (parent filtering), so that pair is left out.
    """
    return [
        (arm, obstacle)
        for arm in scenario.arm.link_geoms
        for obstacle in obstacle_names(scenario)
        if (arm, obstacle) != (link_geom(1), HOUSING_GEOM)
    ]


def crossing_pairs(spec: mujoco.MjSpec, link_geoms: tuple[str, ...]) -> list[tuple[str, str]]:
    """(link geom, link geom) pairs of an arm's spec that can collide (`link_geoms`
    shoulder first): links that are not adjacent and whose contype and conaffinity bits
    meet (a generated arm's do; models/arm.xml has no such pair).

    Adjacent links share a hinge, where their capsules always overlap; MuJoCo's parent
    filtering never tests them. Where the compiled loop cannot read contacts itself
    (`sim.physics.contacts`), the sensors of these pairs make it hand a step to Python
    near a crossing, as near a wall, so that its contact is reported.
    """
    links = [spec.geom(name) for name in link_geoms]
    return [
        (a.name, b.name)
        for i, a in enumerate(links)
        for b in links[i + 2 :]
        if a.contype & b.conaffinity or b.contype & a.conaffinity
    ]


def build_model(scenario: Scenario, textures: bool = True) -> mujoco.MjModel:
    """Compile the scene: arm, walls as static boxes, target site, keyframe `initial`.

    Distance sensors named "ARM_GEOM|OBSTACLE_GEOM" measure each pair's signed distance,
    then those named "LINK_GEOM|LINK_GEOM" each pair of links that can cross.

    Args:
        scenario: The scene's scenario.
        textures: Whether to keep the MJCF's textures. The physics leaves them out
            (`sim.physics.loop.prepare`): no one renders its model (the renders and the
            viewer draw its data with a model of their own), and generating the arm
            MJCF's skybox and checker texels is over 90 % of the compile: on 2 cores
            some 25 ms a run, a quarter of a 10 s run's 10,000 bare steps.
    """
    try:
        spec = build_spec(scenario)
        if not textures:
            for material in spec.materials:
                material.textures = [""] * len(material.textures)
            for texture in list(spec.textures):
                spec.delete(texture)
        return spec.compile()
    except ValueError as err:
        raise ModelError(
            f"{scenario.model_label}: scene does not compile: {one_line(err)}"
        ) from None
