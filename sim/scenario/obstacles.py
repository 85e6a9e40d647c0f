"""Obstacles of a scenario: the `[[obstacle]]` tables read and written (the checks every
scenario's obstacles pass however it was made are `sim.scenario.obstacle_checks`').

A table is one obstacle of a registered kind (`controller.obstacles`): its `kind`, its
`name`, its `centre` at t = 0 [m] and the path of that centre (`controller.paths`): none
(it stays), a constant `velocity` [m/s], or an `orbit`; then the kind's own `fields` (a
disc's `radius` [m], a box's `size`, `angle` and `spin`), and an optional `beta`.
`PATH_FORMATS` says how a file states each path of `controller.paths.PATHS` and how a
resolved scenario writes it back, so that a report's scenario reads back equal.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from controller import ParameterError
from controller.obstacles import Field, Obstacle, function_name, kind_named, kinds
from controller.paths import PATHS, Drift, Fixed, Orbit, Path
from sim.errors import OptionError, ScenarioError
from sim.json_document import Document
from sim.limits import MAX_GAIN
from sim.scenario.fields import number, numbers, require
from sim.value_checks import check_keys, require_at_most

ON_ORBIT = 1e-6  # [m]: how far an orbit's `centre` may lie from its circle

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
                f"{field}.phase puts the obstacle at t = 0, [{x:.9g}, {y:.9g}]; allowed: "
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
KEY_OF = {PATHS[key]: key for key in PATH_FORMATS}  # a path's type -> its key
# The keys of every kind's table; each kind adds its `fields`.
OBSTACLE_KEYS: Document = {
    "kind": str,
    "name": str,
    "centre": list,
    "beta": float,
    **dict.fromkeys(MOVING_KEYS),
}


def read_obstacles(
    value: Any, links: int, src: str
) -> tuple[tuple[Obstacle, ...], tuple[tuple[str, float], ...]]:
    """The obstacles of the file's `[[obstacle]]` tables, and the beta each table's
    `beta` gives each of its obstacle's avoidance functions, link 1 first
    (`controller.obstacles.function_name`).

    Args:
        value: The document's `obstacle`.
        links: The arm's number of links.
        src: The file, as messages name it.
    """
    if not isinstance(value, list):
        raise ScenarioError(
            f"{src}: 'obstacle' must be an array of tables ([[obstacle]]), got {value!r}"
        )
    obstacles, betas = [], []
    for i, table in enumerate(value):
        where = f"obstacle[{i}]"
        if not isinstance(table, dict):
            raise ScenarioError(f"{src}: {where} must be a table ([[obstacle]]), got {table!r}")
        obstacle, beta = _read_obstacle(table, where, src)
        obstacles.append(obstacle)
        if beta is not None:
            betas += [(function_name(obstacle.name, k), beta) for k in range(1, links + 1)]
    return tuple(obstacles), tuple(betas)


def _read_obstacle(table: Document, where: str, src: str) -> tuple[Obstacle, float | None]:
    """The obstacle of one table, `where` (`obstacle[0]`), and its `beta` if it gives one."""
    kind = require(table, "kind", where, src)
    if not isinstance(kind, str) or kind not in kinds():
        raise ScenarioError(
            f"{src}: {where}.kind must be one of {', '.join(kinds())} (the registered "
            f"kinds), got {kind!r}"
        )
    cls = kind_named(kind)
    check_keys(
        table, {**OBSTACLE_KEYS, **dict.fromkeys(f.key for f in cls.fields)}, f"{where}.", src
    )
    name = require(table, "name", where, src)
    if not isinstance(name, str):
        raise ScenarioError(f"{src}: {where}.name must be a string, got {name!r}")
    start = _pair(
        numbers(
            require(table, "centre", where, src), 2, f"{where}.centre", src, "x, y at t = 0 [m]"
        )
    )
    own = {field.key: _read_field(table, field, where, src) for field in cls.fields}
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
        return cls(name=name, path=path, **own), beta  # type: ignore[call-arg]
    except ParameterError as err:
        raise ScenarioError(f"{src}: {where}: {err}") from None


def _read_field(table: Document, field: Field, where: str, src: str) -> Any:
    """One of a kind's fields: a number or a pair, > 0 where the kind says."""
    if field.key not in table and field.default is not None:
        return field.default
    value, name = require(table, field.key, where, src), f"{where}.{field.key}"
    if field.count == 1:
        return number(value, name, src, positive=field.positive)
    pair = numbers(value, field.count, name, src, field.meaning)
    for i, v in enumerate(pair):
        if field.positive and not v > 0.0:
            raise ScenarioError(f"{src}: {name}[{i}] must be > 0, got {v!r}")
    return pair


def obstacle_table(obstacle: Obstacle) -> Document:
    """The `[[obstacle]]` table of an obstacle, which `read_obstacles` reads back equal
    (the betas of its functions are `[beta]`'s in a resolved scenario)."""
    path = PATH_FORMATS[KEY_OF[type(obstacle.path)]].write(obstacle.path)
    centre = path.pop("centre")
    own = {f.key: _written(getattr(obstacle, f.key)) for f in obstacle.fields}
    return {"kind": obstacle.kind, "name": obstacle.name, "centre": centre, **own, **path}


def _written(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value
