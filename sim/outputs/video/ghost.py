"""The kinematic solution drawn as a translucent ghost arm beside the physics arm.

The ghost is the continuous kinematic model (system (4), `simulate_kinematic`) from the
same start, sampled at the video's frame times, so that the deviation `python -m sim
compare` measures can be seen: where the physics arm is pushed off its path (a contact),
the two part. It is drawn into MuJoCo's scene as user geoms after `update_scene`, a
capsule along each of the n links and a sphere at each joint between two links,
`GHOST_WIDTH` times the links' radius so that where the two coincide it reads as a halo
around the physics arm.
"""

from __future__ import annotations

import mujoco
import numpy as np

from controller import link_ends
from controller.params import ArmGeometry
from sim.arm_mjcf import ArmProperties
from sim.choices import Array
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
            geometry: Link lengths [m] of the n links.
            t: Sample times (m,) [s], ascending.
            q: Joint angles at those times (m, n) [rad].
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
        """Joint angles at time t [s] (n,), linear between samples, held after the last."""
        return np.array([np.interp(t, self.t, column) for column in self.q.T])

    def joints(self, t: float) -> Array:
        """The shoulder, then the far end of each link (the last is the end-effector), at
        time t (n + 1, 3) [m], in the plane z = 0."""
        points = np.zeros((self.geometry.joints + 1, 3))
        points[1:, :2] = link_ends(self.geometry, self.angles(t))
        return points

    def reached(self) -> Array:
        """Every link's far end at every sample (m n, 2) [m]: what a camera must frame."""
        return reach_points(self.geometry, self.q)

    @property
    def spans(self) -> tuple[float, ...]:
        """Each link capsule's length [m]: link 1's from where its geometry starts."""
        lengths = self.geometry.lengths
        return (lengths[0] - self.arm.link1_start, *lengths[1:])

    def pieces(self, t: float) -> list[tuple[mujoco.mjtGeom, float, Array, Array]]:
        """The ghost at time t [s] as geoms: (type, radius [m], start, end [m]) of a
        capsule along each link, then of a sphere (start = end) on each joint between two
        links; what `draw` draws and the browser viewer poses (`sim.outputs.web.scene`)."""
        points = self.joints(t)
        width = GHOST_WIDTH * self.arm.link_radius
        # Link 1's geometry starts off the shoulder axis, as the physics arm's does.
        fraction = self.arm.link1_start / self.geometry.lengths[0]
        starts = [points[0] + fraction * (points[1] - points[0]), *points[1:-1]]
        capsule, sphere = mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_SPHERE
        links = [(capsule, width, a, b) for a, b in zip(starts, points[1:], strict=True)]
        return links + [(sphere, 1.5 * width, joint, joint) for joint in points[1:-1]]

    def draw(self, scene: mujoco.MjvScene, t: float) -> None:
        """Add the ghost at time t [s] to `scene` as user geoms (none if it is full)."""
        for kind, width, start, end in self.pieces(t):
            _add(scene, kind, width, start, end)


def reach_points(geometry: ArmGeometry, q: Array) -> Array:
    """Every link's far end of joint angles q (m, n): (m n, 2) [m]."""
    return link_ends(geometry, q).reshape(-1, 2)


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
