"""Obstacles of a scenario: the `[[obstacle]]` tables read and written, and the checks
every scenario's discs pass however it was made.

A table is one disc (`controller.obstacles.Disc`): its `name`, `radius` [m] and `centre`
at t = 0 [m], and the path of that centre (`controller.paths`): none (it stays), a
constant `velocity` [m/s], or an `orbit`. `PATH_FORMATS` says how a file states each
path of `controller.paths.PATHS` and how a resolved scenario writes it back, so that a
report's scenario reads back equal.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from controller import Margins, ParameterError
from controller.obstacles import Disc, DiscAvoidance, disc_function_name
from controller.paths import PATHS, Drift, Fixed, Orbit, Path
from sim.errors import OptionError, OutsideDomain, ScenarioError
from sim.json_document import Document
from sim.limits import MAX_GAIN, MAX_NAME
from sim.scenario.fields import number, numbers, require
from sim.value_checks import check_keys, require_at_most

KINDS = ("disc",)  # what `kind` may say
MAX_OBSTACLES = 100  # tables of one scenario: each adds an avoidance function per link
# The scene's wall boxes, each a body and a geom of that name (`sim.physics.scene.
# wall_boxes`, which sim/scenario may not import): no disc may take one, with or without
# a rectangle, so that adding walls never makes a scenario's names clash.
WALL_NAMES = ("left_wall", "right_wall", "floor", "roof")
ON_ORBIT = 1e-6  # [m]: how far an orbit's `centre` may lie from its circle
# The target check samples a moving disc's path at times this far apart along it [m],
# at most `MAX_TARGET_TIMES` times in one run.
TARGET_STEP = 1e-3
MAX_TARGET_TIMES = 10**6
_CHUNK = 1 << 16  # times evaluated at once by the target check: 3 MB of path states

STAYS = "fixed"  # the path of a table that names none, a key of `PATHS`
ORBIT_KEYS: Document = {"centre": list, "radius": float, "period": float, "phase": float}

Point = tuple[float, float]


@dataclass(frozen=True)
class PathFormat:
    """How a scenario file states one path of `controller.paths.PATHS`.

    Attributes:
        read: The path from the table's `centre`, c(0) [m], the value of its key of the
            path's name (None for `Fixed`, which has none), the table's name in
            messages (`obstacle[0]`) and the file's.
        write: The table's `centre` and that key for a path, which `read` reads back
            equal.
    """

    read: Callable[[Point, Any, str, str], Path]
    write: Callable[[Any], Document]


def _pair(values: tuple[float, ...]) -> Point:
    return values[0], values[1]


def _read_drift(start: Point, value: Any, where: str, src: str) -> Drift:
    field = f"{where}.velocity"
    return Drift(start, _pair(numbers(value, 2, field, src, "its velocity x, y [m/s]")))


def _read_orbit(start: Point, value: Any, where: str, src: str) -> Orbit:
    """The orbit through `start` about `orbit.centre`; with `phase` (what resolved
    scenarios write: the angle of c(0) from the circle's centre [rad]) the orbit at that
    angle, which a start recomputed from the circle would not always give to the bit."""
    field = f"{where}.orbit"
    if not isinstance(value, dict):
        raise ScenarioError(
            f"{src}: {field} must be a table {{centre = [x, y], radius = r, period = T}}, "
            f"got {value!r}"
        )
    check_keys(value, ORBIT_KEYS, f"{field}.", src)
    centre = _pair(
        numbers(require(value, "centre", field, src), 2, f"{field}.centre", src, "x, y [m]")
    )
    radius = number(require(value, "radius", field, src), f"{field}.radius", src, positive=True)
    period = number(require(value, "period", field, src), f"{field}.period", src, positive=True)
    if "phase" in value:
        orbit = Orbit(centre, radius, period, number(value["phase"], f"{field}.phase", src))
        x, y = orbit.position(0.0)
        off = math.hypot(start[0] - x, start[1] - y)
        if not off <= ON_ORBIT:
            raise ScenarioError(
                f"{src}: {where}.centre {list(start)} is {off:.3g} m from where "
                f"{field}.phase puts the disc at t = 0, [{x:.9g}, {y:.9g}]; allowed: "
                f"{ON_ORBIT:g} m"
            )
        return orbit
    distance = math.hypot(start[0] - centre[0], start[1] - centre[1])
    if not abs(distance - radius) <= ON_ORBIT:
        raise ScenarioError(
            f"{src}: {where}.centre is {distance:.9g} m from {field}.centre, but "
            f"{field}.radius is {radius!r} m; allowed: a centre on the orbit, within "
            f"{ON_ORBIT:g} m"
        )
    return Orbit.through(start, centre, period)


def _write_orbit(path: Orbit) -> Document:
    start = [float(v) for v in path.position(0.0)]
    circle = {"centre": list(path.centre), "radius": path.radius, "period": path.period}
    return {"centre": start, "orbit": {**circle, "phase": path.phase}}


PATH_FORMATS: dict[str, PathFormat] = {
    STAYS: PathFormat(
        lambda start, _v, _f, _s: Fixed(start), lambda p: {"centre": list(p.centre)}
    ),
    "velocity": PathFormat(
        _read_drift, lambda p: {"centre": list(p.start), "velocity": list(p.velocity)}
    ),
    "orbit": PathFormat(_read_orbit, _write_orbit),
}
MOVING_KEYS = tuple(key for key in PATH_FORMATS if key != STAYS)
_KEY_OF = {PATHS[key]: key for key in PATH_FORMATS}
OBSTACLE_KEYS: Document = {
    "kind": str,
    "name": str,
    "centre": list,
    "radius": float,
    "beta": float,
    **dict.fromkeys(MOVING_KEYS),
}


def read_obstacles(
    value: Any, links: int, src: str
) -> tuple[tuple[Disc, ...], tuple[tuple[str, float], ...]]:
    """The discs of the file's `[[obstacle]]` tables, and the beta each table's `beta`
    gives each of its disc's avoidance functions, link 1 first (`disc_function_name`).

    Args:
        value: The document's `obstacle`.
        links: The arm's number of links.
        src: The file, as messages name it.
    """
    if not isinstance(value, list):
        raise ScenarioError(
            f"{src}: 'obstacle' must be an array of tables ([[obstacle]]), got {value!r}"
        )
    discs, betas = [], []
    for i, table in enumerate(value):
        where = f"obstacle[{i}]"
        if not isinstance(table, dict):
            raise ScenarioError(f"{src}: {where} must be a table ([[obstacle]]), got {table!r}")
        disc, beta = _read_obstacle(table, where, src)
        discs.append(disc)
        if beta is not None:
            betas += [(disc_function_name(disc.name, k), beta) for k in range(1, links + 1)]
    return tuple(discs), tuple(betas)


def _read_obstacle(table: Document, where: str, src: str) -> tuple[Disc, float | None]:
    """The disc of one table, `where` (`obstacle[0]`), and its `beta` if it gives one."""
    check_keys(table, OBSTACLE_KEYS, f"{where}.", src)
    kind = require(table, "kind", where, src)
    if kind not in KINDS:
        raise ScenarioError(f"{src}: {where}.kind must be one of {', '.join(KINDS)}, got {kind!r}")
    name = require(table, "name", where, src)
    if not isinstance(name, str):
        raise ScenarioError(f"{src}: {where}.name must be a string, got {name!r}")
    start = _pair(
        numbers(
            require(table, "centre", where, src), 2, f"{where}.centre", src, "x, y at t = 0 [m]"
        )
    )
    radius = number(require(table, "radius", where, src), f"{where}.radius", src, positive=True)
    beta = None
    if "beta" in table:
        beta = number(table["beta"], f"{where}.beta", src, positive=True)
        try:
            require_at_most(f"{src}: {where}.beta", beta, MAX_GAIN, "")
        except OptionError as err:
            raise ScenarioError(str(err)) from None
    given = [key for key in MOVING_KEYS if key in table]
    if len(given) > 1:
        raise ScenarioError(
            f"{src}: {where} gives {' and '.join(given)}; allowed: at most one of "
            f"{', '.join(MOVING_KEYS)}"
        )
    key = given[0] if given else STAYS
    try:
        path = PATH_FORMATS[key].read(start, table.get(key), where, src)
        return Disc(name, radius, path), beta
    except ParameterError as err:
        raise ScenarioError(f"{src}: {where}: {err}") from None


def obstacle_table(disc: Disc) -> Document:
    """The `[[obstacle]]` table of a disc, which `read_obstacles` reads back equal (the
    betas of its functions are `[beta]`'s in a resolved scenario)."""
    path = PATH_FORMATS[_KEY_OF[type(disc.path)]].write(disc.path)
    centre = path.pop("centre")
    return {"kind": "disc", "name": disc.name, "centre": centre, "radius": disc.radius, **path}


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
        if type(disc.path) not in _KEY_OF:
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
