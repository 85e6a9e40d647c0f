"""What the video's camera frames, and from where: the top view or a perspective view.

The region to frame is a box in the plane of motion: the rectangle with its walls when
the scenario has one, else the reach the run actually used (the far end of each of the
n links over a run, the target and the shoulder housing), and either way every obstacle
wherever its path takes it over the run, with a margin. The camera is a
pinhole of fixed vertical field of view `FOVY`, placed at the distance at which that box,
widened to the frame's aspect, fills the frame:

    half_height = (1 + MARGIN) max(h_y, h_x / (aspect (1 - f))),  d = half_height / tan(FOVY / 2)

with f the fraction of the width the text box takes.

The top view looks down -z from (c_x, c_y, d), the image's up along +y (up against
gravity); a strip on the left of the frame is left to the text box, the box framed in the
rest. The perspective view looks at the same centre from `PERSPECTIVE_TURN` to the
right and `PERSPECTIVE_RISE` above, `PERSPECTIVE_BACK` times farther, so that the
foreshortened box still fits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from controller.obstacles import Obstacle
from sim.choices import Array
from sim.outputs.video.options import Camera
from sim.physics.scene import WALL_THICKNESS
from sim.scenario import Scenario

FOVY = 30.0  # [deg]: a long lens, so that the top view is nearly orthographic
MARGIN = 0.06  # of the half-height, around what is framed
PERSPECTIVE_TURN = math.radians(30.0)  # about the vertical (+y) axis
PERSPECTIVE_RISE = math.radians(20.0)  # above the plane of the arm's base
PERSPECTIVE_BACK = 1.25
# Samples of a moving obstacle's path at most: a path too fast for samples half its reach
# apart is padded by its longer steps instead (`obstacle_extent`).
MAX_PATH_SAMPLES = 10_000


@dataclass(frozen=True)
class Extent:
    """An axis-aligned box in the plane of motion [m].

    Attributes:
        x: (min, max) along x [m].
        y: (min, max) along y [m].
    """

    x: tuple[float, float]
    y: tuple[float, float]

    @classmethod
    def around(cls, points: Array) -> Extent:
        """The smallest box holding points (n, 2 or 3) [m]."""
        lo, hi = np.min(points[:, :2], axis=0), np.max(points[:, :2], axis=0)
        return cls((float(lo[0]), float(hi[0])), (float(lo[1]), float(hi[1])))

    def union(self, other: Extent) -> Extent:
        """The smallest box holding both."""
        return Extent(
            (min(self.x[0], other.x[0]), max(self.x[1], other.x[1])),
            (min(self.y[0], other.y[0]), max(self.y[1], other.y[1])),
        )

    def widened(self, by: float) -> Extent:
        """The box grown by `by` [m] on every side."""
        return Extent((self.x[0] - by, self.x[1] + by), (self.y[0] - by, self.y[1] + by))


def path_samples(obstacle: Obstacle, t_end: float) -> tuple[Array, float]:
    """Times (N,) [s] evenly from 0 to t_end between which the centre of `obstacle`
    moves at most half its reach (the radius of the circle about its centre that holds
    it; N at most `MAX_PATH_SAMPLES`), and the most its centre can move between two of
    them [m]: the path's top speed times their spacing."""
    reach = obstacle.footprint(0.0).reach
    travel = obstacle.path.speed * t_end  # the longest distance the centre can cover [m]
    count = min(MAX_PATH_SAMPLES, max(2, math.ceil(2 * travel / reach) + 1))
    return np.linspace(0.0, t_end, count), travel / (count - 1)


def obstacle_extent(obstacle: Obstacle, t_end: float) -> Extent:
    """A box that holds the whole of `obstacle` at every time from 0 to t_end [s].

    The box of its centre at `path_samples`, grown by its reach (which holds it at any
    angle) and half the most the centre moves between two samples: any time lies within
    half a spacing of a sample, so the box holds a fixed obstacle at its reach and is
    never short for a moving one.
    """
    times, gap = path_samples(obstacle, t_end)
    reach = obstacle.footprint(0.0).reach
    return Extent.around(obstacle.path.position(times)).widened(reach + gap / 2)


def scenario_extent(scenario: Scenario, t_end: float, reached: Array | None = None) -> Extent:
    """What to frame over a run from 0 to t_end [s]: the rectangle and its walls, else the
    link ends `reached` (m, 2) [m] over the runs shown with the target and the housing
    (when None, the whole disc of reach: the sum of the link lengths); and every
    obstacle over the run (`obstacle_extent`)."""
    extent = _room_extent(scenario, reached)
    for obstacle in scenario.obstacles:
        extent = extent.union(obstacle_extent(obstacle, t_end))
    return extent


def _room_extent(scenario: Scenario, reached: Array | None) -> Extent:
    """The rectangle and its walls, else the arm's reach (`scenario_extent`)."""
    if scenario.rectangle is not None:
        t = WALL_THICKNESS
        a, b = scenario.rectangle.a, scenario.rectangle.b
        return Extent((-t, a + t), (-t, b + t))
    r = scenario.arm.housing_radius
    housing = Extent((-r, r), (-r, r))
    if reached is None:
        reach = scenario.geometry.reach
        return housing.union(Extent((-reach, reach), (-reach, reach)))
    target = np.array([[scenario.target.x, scenario.target.y]])
    return housing.union(Extent.around(np.concatenate((reached[:, :2], target))))


def place_camera(
    model: mujoco.MjModel,
    camera: str,
    extent: Extent,
    kind: Camera,
    aspect: float,
    reserved_left: float = 0.0,
) -> None:
    """Set the pose and field of view of `model`'s camera `camera` to frame `extent` in a
    frame of width / height `aspect` (module docstring), in the part of the frame right
    of a `reserved_left` fraction of its width, which the text box covers."""
    cx, cy = (extent.x[0] + extent.x[1]) / 2, (extent.y[0] + extent.y[1]) / 2
    hx, hy = (extent.x[1] - extent.x[0]) / 2, (extent.y[1] - extent.y[0]) / 2
    half = (1 + MARGIN) * max(hy, hx / (aspect * (1 - reserved_left)))
    distance = half / math.tan(math.radians(FOVY) / 2)
    centre = np.array((cx, cy, 0.0))
    if kind == "top":
        back = np.array((0.0, 0.0, 1.0))
    else:
        distance *= PERSPECTIVE_BACK
        back = np.array(
            (
                math.sin(PERSPECTIVE_TURN) * math.cos(PERSPECTIVE_RISE),
                math.sin(PERSPECTIVE_RISE),
                math.cos(PERSPECTIVE_TURN) * math.cos(PERSPECTIVE_RISE),
            )
        )
    quat = _looking_at(back)
    # Sliding the camera left along its own x axis puts the framed box right of centre by
    # half the reserved width: d tan(FOVY / 2) aspect is half the frame's width at the
    # box's centre [m] (`half` itself in the top view).
    right = _right_of(back)
    frame_half_width = distance * math.tan(math.radians(FOVY) / 2) * aspect
    eye = centre + distance * back - reserved_left * frame_half_width * right
    cam = model.camera(camera).id
    model.cam_pos[cam] = eye
    model.cam_quat[cam] = quat
    model.cam_fovy[cam] = FOVY


def _looking_at(back: Array) -> Array:
    """The quaternion of a MuJoCo camera looking along -`back` (a unit vector), +y up.

    A camera looks along its -z with +y up in the image: z = back, x = up x z / |.|,
    y = z x x, the rotation's columns.
    """
    z = back
    x = _right_of(back)
    y = np.cross(z, x)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.stack((x, y, z), axis=1).reshape(-1))
    return quat


def _right_of(back: Array) -> Array:
    """The image's right, +y up x `back`, normalised, of a camera looking along -`back`."""
    x = np.cross(np.array((0.0, 1.0, 0.0)), back)
    return x / np.linalg.norm(x)
