"""The checks every scenario's obstacles pass however it was made: how many, of
registered kinds, on paths a file can state, names of their own, within `MAX_REACH` of
the base; none overlapping a link at the start (its line) and none covering the target
at any time of a run."""

from __future__ import annotations

import math
from collections.abc import Callable

import mujoco
import numpy as np

from controller import ArmGeometry, link_ends
from controller.obstacles import Obstacle, ObstacleAvoidance, kinds, segment_distance
from sim.errors import OutsideDomain, ScenarioError
from sim.limits import MAX_NAME
from sim.scenario.obstacles import KEY_OF, PATH_FORMATS
from sim.value_checks import over_cap

MAX_OBSTACLES = 100  # tables of one scenario: each adds an avoidance function per link
# How far from the base an obstacle may reach at t = 0 [m], its centre's distance plus
# the radius of the circle about its centre that holds it: far beyond any room an arm
# is put in, and short of where a kind's W overflows (a box's u^8, beyond 1e38 of its
# half-size), which would otherwise be blamed on the start.
MAX_REACH = 1e3
# The scene's wall boxes, each a body and a geom of that name (`sim.physics.scene.
# wall_boxes`, which sim/scenario may not import): no obstacle may take one, with or without
# a rectangle, so that adding walls never makes a scenario's names clash.
WALL_NAMES = ("left_wall", "right_wall", "floor", "roof")

# The target check samples a moving obstacle at times this far apart along the path of
# its fastest point [m],
# at most `MAX_TARGET_TIMES` times in one run.
TARGET_STEP = 1e-3
MAX_TARGET_TIMES = 10**6
_CHUNK = 1 << 16  # times evaluated at once by the target check: 3 MB of path states


def check_obstacles(
    obstacles: tuple[Obstacle, ...], arm: Callable[[], mujoco.MjSpec], label: str, src: str
) -> None:
    """At most `MAX_OBSTACLES` obstacles, each of a registered kind, on a path a file
    can state, with a name of its own that no wall and no body or geom of the arm has
    (an obstacle is a body and a geom of its name in the scene), reaching at most
    `MAX_REACH` from the base.

    Args:
        obstacles: The scenario's.
        arm: The arm's spec, asked for only when there are obstacles.
        label: How messages name the arm.
        src: The scenario, as messages name it.

    Raises:
        ScenarioError: The first obstacle that is not so.
    """
    if not obstacles:
        return
    if len(obstacles) > MAX_OBSTACLES:
        raise ScenarioError(f"{src}: {len(obstacles)} obstacles; allowed: at most {MAX_OBSTACLES}")
    spec = arm()
    taken = {e.name: f"a body or geom of {label}" for e in (*spec.bodies, *spec.geoms)}
    taken.update(dict.fromkeys(WALL_NAMES, "a wall of the scene"))
    seen: set[str] = set()
    for obstacle in obstacles:
        if not isinstance(obstacle, Obstacle) or getattr(obstacle, "kind", None) not in kinds():
            raise ScenarioError(
                f"{src}: obstacles must be of the registered kinds ({', '.join(kinds())}), "
                f"got {obstacle!r}"
            )
        if type(obstacle.path) not in KEY_OF:
            raise ScenarioError(
                f"{src}: obstacle {obstacle.name} follows a {type(obstacle.path).__name__}, "
                f"which a scenario file cannot state; allowed: {', '.join(PATH_FORMATS)} "
                "(sim/scenario/obstacles.py, PATH_FORMATS)"
            )
        if len(obstacle.name) > MAX_NAME:
            raise ScenarioError(
                f"{src}: obstacle name has {len(obstacle.name)} characters; allowed: {MAX_NAME}"
            )
        if obstacle.name in seen:
            raise ScenarioError(
                f"{src}: two obstacles are named {obstacle.name}; allowed: a name of its own each"
            )
        reach = float(np.hypot(*obstacle.path.position(0.0))) + obstacle.footprint(0.0).reach
        if not reach <= MAX_REACH:
            raise ScenarioError(
                f"{src}: obstacle {obstacle.name} reaches up to {over_cap(reach, MAX_REACH)} m "
                f"from the base at t = 0; allowed: at most {MAX_REACH:g} m"
            )
        if obstacle.name in taken:
            raise ScenarioError(
                f"{src}: obstacle name {obstacle.name} is taken by {taken[obstacle.name]}; "
                "allowed: another name"
            )
        seen.add(obstacle.name)


def overlap_line(function: ObstacleAvoidance, q: np.ndarray, value: float, variant: str) -> str:
    """The line for an obstacle that overlaps a link at joint angles q (n,) [rad] at t = 0,
    where its W = `value` <= 0:
    how deep the link's axis is in it, or in its margin (the link's radius plus the gap);
    or, where the kind's W keeps a wider berth than the margin (a box's rounded
    boundary), how far the axis is outside."""
    obstacle, margin, k = function.obstacle, function.margin, function.link
    ends = np.vstack((np.zeros((1, 2)), link_ends(ArmGeometry(function.lengths), q)))
    distance = segment_distance(obstacle.footprint(0.0), ends[k - 1], ends[k])
    inside = f"its margin ({margin:g} m)" if margin else "it"
    where = (
        f"{margin - distance:.3g} m inside {inside}"
        if distance <= margin
        else f"{distance - margin:.3g} m outside {inside}, inside the rounded boundary its "
        f"avoidance function keeps (W = {value:.3g} {obstacle.unit})"
    )
    return (
        f"obstacle {obstacle.name} overlaps link {k} at t = 0 ({variant} variant): {where}; "
        "allowed: a start clear of it"
    )


def check_points_clear(
    obstacles: tuple[Obstacle, ...],
    points: tuple[tuple[str, str, np.ndarray, float], ...],
    t_final: float,
    variant: str,
    src: str,
) -> None:
    """No obstacle covers any of `points` at any time of a run, 0 <= t <= t_final [s]:
    each farther from each point than the point's margin, a fixed obstacle exactly, a
    moving one at times `TARGET_STEP` apart along the path of its fastest point.

    Args:
        points: What each is in messages ("the target") and where ("(2.2, 5.2)"), where
            it is (2,) [m] and the margin it keeps [m] (the end-effector's for the
            target, the housing's radius for the base).

    Raises:
        OutsideDomain: The first obstacle, and the first time, that covers one.
        ScenarioError: A path too long to sample within `MAX_TARGET_TIMES`.
    """
    for obstacle in obstacles:
        for what, place, point, margin in points:
            found = _first_cover(obstacle, point, margin, t_final, src)
            if found is None:
                continue
            t, distance = found
            when = f" at t = {t:.3f} s" if obstacle.moving else ""
            if distance < 0:
                where = f"{-distance:.4g} m inside it"
            elif distance <= margin:
                where = f"{distance:.4g} m from it, within its margin {margin:.4g} m"
            else:  # inside the wider berth the kind's W keeps (a box's rounded outline)
                where = (
                    f"{distance:.4g} m from it, beyond its margin {margin:.4g} m but inside "
                    "the rounded outline its avoidance function keeps"
                )
            raise OutsideDomain(
                f"{src}: obstacle {obstacle.name} covers {what} {place}{when} ({variant} "
                f"variant): {what} is {where}; allowed: an obstacle that leaves it clear"
            )


def _first_cover(
    obstacle: Obstacle, target: np.ndarray, margin: float, t_final: float, src: str
) -> tuple[float, float] | None:
    """The first sampled time [s] at which the obstacle covers the point with `margin`
    [m] (`Obstacle.covers`), with the point's distance from its edge [m]; None if at
    none."""
    length = obstacle.speed * t_final  # the longest its fastest point can travel [m]
    cap = TARGET_STEP * MAX_TARGET_TIMES
    if not length <= cap:
        raise ScenarioError(
            f"{src}: obstacle {obstacle.name} travels up to {over_cap(length, cap)} m in "
            f"t_final = {t_final:g} s; allowed: at most {cap:g} m (the target check samples "
            f"its path every {TARGET_STEP:g} m)"
        )
    intervals = math.ceil(length / TARGET_STEP) if obstacle.moving else 0
    times = np.linspace(0.0, t_final, intervals + 1)
    for first in range(0, times.size, _CHUNK):
        t = times[first : first + _CHUNK]
        hits = np.flatnonzero(obstacle.covers(target, margin, t))
        if hits.size:
            when = float(t[hits[0]])
            return when, float(obstacle.footprint(when).distance(target))
    return None
