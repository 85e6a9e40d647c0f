"""The moving obstacles' mocap bodies: each one's motion, and where the physics loop puts
it before each step.

A row of the motion (`MOTION_COLUMNS`) is the path's seven coefficients
(`controller.paths`), then its angle at t = 0 [rad] and its rate [rad/s]
(`controller.obstacles.Obstacle.turning`): the loop places the body by the path's
compiled form, and turns it about z only where it turns.
"""

from __future__ import annotations

import math

import mujoco
import numba
import numpy as np

from controller.compiled import path_one
from controller.paths import Fixed
from sim.choices import Array
from sim.scenario import Scenario

TURN, TURN_RATE = 7, 8  # the columns after the path's
MOTION_COLUMNS = 9


def mocap_paths(model: mujoco.MjModel, scenario: Scenario) -> tuple[tuple[str, ...], Array]:
    """The moving obstacles in the order of the model's mocap bodies, and each one's
    motion (mocaps, 9), as the physics loop moves them: its path's coefficients
    (`controller.paths`), its angle at t = 0 [rad] and its rate [rad/s]
    (`controller.obstacles.Obstacle.turning`)."""
    by_name = {o.name: o for o in scenario.obstacles if o.moving}
    names, paths = [""] * model.nmocap, np.zeros((model.nmocap, MOTION_COLUMNS))
    for body in range(model.nbody):
        i = model.body_mocapid[body]
        if i < 0:
            continue
        name = model.body(body).name
        obstacle = by_name.get(name)
        # A mocap body of the arm's own MJCF is none of the scenario's: it stays put.
        if obstacle is None:
            names[i], paths[i, :7] = name, Fixed(tuple(model.body_pos[body, :2])).coefficients
            continue
        names[i] = name
        paths[i] = (*obstacle.path.coefficients, *obstacle.turning)
    return tuple(names), paths


@numba.njit(cache=True, error_model="numpy", inline="always")
def place_obstacles(paths: Array, t: float, pos: Array, quat: Array, centre: Array) -> None:
    """Each mocap body where its path is at time t [s] into pos (mocaps, 3), turned about
    z where it turns, by theta: the quaternion (cos, 0, 0, sin)(theta / 2) into quat
    (mocaps, 4); centre (3, 2) is work space."""
    for i in range(paths.shape[0]):
        path_one(paths[i], t, centre)
        pos[i, 0], pos[i, 1] = centre[0, 0], centre[0, 1]
        if paths[i, TURN_RATE] != 0.0:
            half = 0.5 * (paths[i, TURN] + paths[i, TURN_RATE] * t)
            quat[i, 0], quat[i, 3] = math.cos(half), math.sin(half)
