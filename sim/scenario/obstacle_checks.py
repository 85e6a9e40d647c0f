"""The checks every scenario's discs pass however it was made: how many, on paths a
file can state, names of their own; none overlapping a link at the start (its line) and
none covering the target at any time of a run."""

from __future__ import annotations

import math
from collections.abc import Callable

import mujoco
import numpy as np

from controller import Margins
from controller.obstacles import Disc, DiscAvoidance
from sim.errors import OutsideDomain, ScenarioError
from sim.limits import MAX_NAME
from sim.scenario.obstacles import KEY_OF, PATH_FORMATS

MAX_OBSTACLES = 100  # tables of one scenario: each adds an avoidance function per link
# The scene's wall boxes, each a body and a geom of that name (`sim.physics.scene.
# wall_boxes`, which sim/scenario may not import): no disc may take one, with or without
# a rectangle, so that adding walls never makes a scenario's names clash.
WALL_NAMES = ("left_wall", "right_wall", "floor", "roof")

# The target check samples a moving disc's path at times this far apart along it [m],
# at most `MAX_TARGET_TIMES` times in one run.
TARGET_STEP = 1e-3
MAX_TARGET_TIMES = 10**6
_CHUNK = 1 << 16  # times evaluated at once by the target check: 3 MB of path states


def check_discs(
    discs: tuple[Disc, ...], arm: Callable[[], mujoco.MjSpec], label: str, src: str
) -> None:
    """At most `MAX_OBSTACLES` discs, each on a path a file can state, each with a name
    of its own that no wall and no body or geom of the arm has (a disc is a body and a
    geom of its name in the scene).

    Args:
        discs: The scenario's.
        arm: The arm's spec, asked for only when there are discs.
        label: How messages name the arm.
        src: The scenario, as messages name it.

    Raises:
        ScenarioError: The first disc that is not so.
    """
    if not discs:
        return
    if len(discs) > MAX_OBSTACLES:
        raise ScenarioError(f"{src}: {len(discs)} obstacles; allowed: at most {MAX_OBSTACLES}")
    spec = arm()
    taken = {e.name: f"a body or geom of {label}" for e in (*spec.bodies, *spec.geoms)}
    taken.update(dict.fromkeys(WALL_NAMES, "a wall of the scene"))
    seen: set[str] = set()
    for disc in discs:
        if not isinstance(disc, Disc):
            raise ScenarioError(f"{src}: obstacles must be discs, got {disc!r}")
        if type(disc.path) not in KEY_OF:
            raise ScenarioError(
                f"{src}: obstacle {disc.name} follows a {type(disc.path).__name__}, which a "
                f"scenario file cannot state; allowed: {', '.join(PATH_FORMATS)} "
                "(sim/scenario/obstacles.py, PATH_FORMATS)"
            )
        if len(disc.name) > MAX_NAME:
            raise ScenarioError(
                f"{src}: obstacle name has {len(disc.name)} characters; allowed: {MAX_NAME}"
            )
        if disc.name in seen:
            raise ScenarioError(
                f"{src}: two obstacles are named {disc.name}; allowed: a name of its own each"
            )
        if disc.name in taken:
            raise ScenarioError(
                f"{src}: obstacle name {disc.name} is taken by {taken[disc.name]}; "
                "allowed: another name"
            )
        seen.add(disc.name)


def overlap_line(function: DiscAvoidance, value: float, variant: str) -> str:
    """The line for a disc that overlaps a link at t = 0, where its W = `value` <= 0."""
    reach = function.disc.radius + function.margin
    # W = 1/2 (d^2 - reach^2) of the link's distance d from the centre; a product, not
    # a power, so that an overflow is inf, not an exception.
    depth = reach - math.sqrt(max(0.0, 2 * value + reach * reach))
    inside = f"its margin (radius + {function.margin:g} m)" if function.margin else "it"
    return (
        f"obstacle {function.disc.name} overlaps link {function.link} at t = 0 ({variant} "
        f"variant): {depth:.3g} m inside {inside}; allowed: a start clear of it"
    )


def check_target_clear(
    discs: tuple[Disc, ...],
    target: np.ndarray,
    t_final: float,
    margins: Margins,
    variant: str,
    src: str,
) -> None:
    """No disc covers the target (2,) [m] at any time of a run, 0 <= t <= t_final [s]:
    each centre farther from it than the radius plus the end-effector's margin, a fixed
    disc's exactly, a moving one's at times `TARGET_STEP` apart along its path.

    Raises:
        OutsideDomain: The first disc, and the first time, that covers it.
        ScenarioError: A path too long to sample within `MAX_TARGET_TIMES`.
    """
    margin = margins.end_effector
    for disc in discs:
        found = _first_cover(disc, target, disc.radius + margin, t_final, src)
        if found is None:
            continue
        t, distance = found
        when = f" at t = {t:.3f} s" if disc.moving else ""
        within = f"its radius {disc.radius:g} m" + (f" + {margin:g} m" if margin else "")
        raise OutsideDomain(
            f"{src}: obstacle {disc.name} covers the target ({target[0]}, {target[1]}){when} "
            f"({variant} variant): its centre is {distance:.4g} m from it, within {within}; "
            "allowed: an obstacle that leaves the target clear"
        )


def _first_cover(
    disc: Disc, target: np.ndarray, reach: float, t_final: float, src: str
) -> tuple[float, float] | None:
    """The first sampled time [s] at which the disc's centre is within `reach` [m] of
    the target, with that distance [m]; None if none is."""
    length = disc.path.speed * t_final  # the longest its centre can travel [m]
    if not length <= TARGET_STEP * MAX_TARGET_TIMES:
        raise ScenarioError(
            f"{src}: obstacle {disc.name} travels up to {length:.3g} m in t_final = "
            f"{t_final:g} s; allowed: at most {TARGET_STEP * MAX_TARGET_TIMES:g} m (the "
            f"target check samples its path every {TARGET_STEP:g} m)"
        )
    intervals = math.ceil(length / TARGET_STEP) if disc.moving else 0
    times = np.linspace(0.0, t_final, intervals + 1)
    for first in range(0, times.size, _CHUNK):
        t = times[first : first + _CHUNK]
        distance = np.hypot(*(disc.path.position(t) - target).T)
        hits = np.flatnonzero(distance <= reach)
        if hits.size:
            return float(t[hits[0]]), float(distance[hits[0]])
    return None
