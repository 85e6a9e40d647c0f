"""The kinematic solution drawn as a translucent ghost arm beside the physics arm.

The ghost is the continuous kinematic model (system (4), `simulate_kinematic`) from the
same start, sampled at the video's frame times, so that the deviation `python -m sim
compare` measures can be seen: where the physics arm is pushed off its path (a contact),
the two part. It is drawn into MuJoCo's scene as user geoms after `update_scene`,
capsules along the links and a sphere at the elbow, `GHOST_WIDTH` times the links'
radius so that where the two coincide it reads as a halo around the physics arm.
"""

from __future__ import annotations

import mujoco
import numpy as np

from controller import forward_kinematics
from controller.kinematics import elbow_position
from controller.params import ArmGeometry
from sim.arm import ArmProperties
from sim.common import Array
from sim.integrate.kinematic import simulate_kinematic
from sim.scenario import Scenario

GHOST_RGBA = np.array([1.0, 1.0, 1.0, 0.45], np.float32)
GHOST_WIDTH = 2.5  # times the link radius


class Ghost:
    """The kinematic arm's pose over a run, and its drawing into a scene."""

    def __init__(self, arm: ArmProperties, geometry: ArmGeometry, t: Array, q: Array) -> None:
        """A ghost from samples.

        Args:
            arm: The arm's link radius and where link 1 starts [m], as the MJCF has them.
            geometry: Link lengths [m].
            t: Sample times (n,) [s], ascending.
            q: Joint angles at those times (n, 2) [rad].
        """
        self.arm = arm
        self.geometry = geometry
        self.t = t
        self.q = q

    @classmethod
    def of(cls, scenario: Scenario, t_final: float, output_step: float) -> Ghost:
        """The kinematic run of `scenario` from FK of its start (as the physics arm),
        sampled every `output_step` [s] to `t_final` [s] or to where it stopped."""
        x0 = scenario.initial_state(fk_start=True)
        # A frame step longer than the run (one frame, at t = 0) still needs a sample at
        # its end for the integrator to have a span.
        step = min(output_step, t_final)
        tr = simulate_kinematic(scenario.control_law(), x0, t_final, step)
        return cls(scenario.arm, scenario.geometry, tr.t, tr.q)

    def angles(self, t: float) -> Array:
        """Joint angles at time t [s] (2,), linear between samples, held after the last."""
        return np.array([np.interp(t, self.t, self.q[:, j]) for j in range(2)])

    def joints(self, t: float) -> Array:
        """Shoulder, elbow and end-effector at time t (3, 3) [m], in the plane z = 0."""
        points = np.zeros((3, 3))
        points[1:, :2] = reach_points(self.geometry, self.angles(t)[None])
        return points

    def reached(self) -> Array:
        """Elbow and end-effector at every sample (2n, 2) [m]: what a camera must frame."""
        return reach_points(self.geometry, self.q)

    def draw(self, scene: mujoco.MjvScene, t: float) -> None:
        """Add the ghost at time t [s] to `scene` as user geoms (none if it is full)."""
        shoulder, elbow, ee = self.joints(t)
        width = GHOST_WIDTH * self.arm.link_radius
        root = shoulder + self.arm.link1_start / self.geometry.lengths[0] * (elbow - shoulder)
        for start, end in ((root, elbow), (elbow, ee)):
            _add(scene, mujoco.mjtGeom.mjGEOM_CAPSULE, width, start, end)
        _add(scene, mujoco.mjtGeom.mjGEOM_SPHERE, 1.5 * width, elbow, elbow)


def reach_points(geometry: ArmGeometry, q: Array) -> Array:
    """Elbows, then end-effectors, of joint angles q (n, 2): (2n, 2) [m]."""
    return np.concatenate((elbow_position(geometry, q), forward_kinematics(geometry, q)))


def _add(scene: mujoco.MjvScene, kind: int, width: float, start: Array, end: Array) -> None:
    """One translucent geom from start to end [m] (a sphere of radius `width` at start)."""
    if scene.ngeom >= scene.maxgeom:
        return
    geom = scene.geoms[scene.ngeom]
    size = np.array([width, 0.0, 0.0])
    mujoco.mjv_initGeom(geom, kind, size, start, np.eye(3).reshape(-1), GHOST_RGBA)
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        mujoco.mjv_connector(geom, kind, width, start, end)
    scene.ngeom += 1
