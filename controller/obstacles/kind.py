"""An obstacle kind: what every layer asks of a shape in the plane of motion, and the
registry that maps a scenario file's `kind = "..."` to its class.

An obstacle kind is one module: a frozen dataclass subclass of `Obstacle` with

- its avoidance function of each link, compiled: `value(row, lengths, ends, t, gq,
  rate) -> W` writes dW/dq (n,) into gq and dW/dt at fixed q into rate[0] [W's unit per
  second] and returns W; `curvature(row, lengths, q, w, t, trig, ends) -> c_h` returns
  the second derivative of tau -> W(q + tau w, t + tau) at tau = 0 (the CBF filter's
  curvature term). Both read one row of the obstacle table (`OBSTACLE_COLUMNS` wide:
  the kind, the link counted from 0, then the kind's `parameters`) and the links' far
  ends (`controller.compiled.ends_one`); neither depends on the carried end-effector
  state p (dW/dp = 0);
- `parameters(margin)`, its row's numbers for a link of radius plus gap `margin` [m];
- `footprint(t)`, the primitive shape it covers at time t, which the scene, the figures
  and the videos draw (`CircleFootprint` or `RectangleFootprint`);
- `level(margin, clearance)`, W at a clearance [m] (where the potential field's push
  starts), and `describe()`, its size in words;
- `fields`, the keys of its scenario-file table besides `kind`, `name`, `centre`, the
  motion and `beta`, each the name of one of its dataclass fields.

`register(cls)` adds it. Compiled code reaches a kind's functions through the same door
as the laws' (`controller.kernel`): each compiled on its own at its signature (cached on
disk beside its source), called at the address of its entry point, which
`addresses(table)` gives per process for the kinds a table holds (only those are
compiled), so that a table built in one process runs in another (Dask). `covers` says
whether a point lies where a link through it would have W <= 0; a kind whose W keeps a
wider berth than its footprint grown by the margin gives its own.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, cast

import numpy as np
from numba import types
from numba.experimental.function_type import _get_jit_address

from controller.kernel import compiled_at, function_at
from controller.params import ParameterError, require_finite
from controller.paths import Path
from controller.types import Array, BoolArray

# The columns of an obstacle table's row: the kind (its place in the registry), the link
# counted from 0, then the kind's parameters, zeros after them.
KIND, LINK, PARAMETERS = 0, 1, 2
OBSTACLE_COLUMNS = 16
MAX_PARAMETERS = OBSTACLE_COLUMNS - PARAMETERS

_F, _V, _M = types.float64, types.float64[::1], types.float64[:, ::1]
VALUE = _F(_V, _V, _M, _F, _V, _V)
CURVATURE = _F(_V, _V, _V, _V, _F, _M, _M)
# The intrinsics as the code that calls them sees them (numba types them itself).
value_at = cast(Callable[[int], Callable[..., float]], function_at(types.FunctionType(VALUE)))
curvature_at = cast(
    Callable[[int], Callable[..., float]], function_at(types.FunctionType(CURVATURE))
)

NAME_CHARACTERS = "a letter, then letters, digits or '_'"
# The keys of a scenario-file table of every kind (`sim.scenario.obstacles`), which no
# kind's own `fields` may take; `path` is the table's motion.
SHARED_KEYS = ("kind", "name", "centre", "beta", "velocity", "orbit", "path")


@dataclass(frozen=True)
class CircleFootprint:
    """A disc in the plane of motion, at one time or at many.

    Attributes:
        centre: (x, y) (..., 2) [m].
        radius: [m].
    """

    centre: Array
    radius: float

    @property
    def reach(self) -> float:
        """The radius of the smallest circle about `centre` that holds it [m]."""
        return self.radius

    def distance(self, points: Array) -> Array:
        """The distance of each point (..., 2) [m] from its edge, negative inside [m]."""
        d = np.asarray(points) - self.centre
        return np.hypot(d[..., 0], d[..., 1]) - self.radius


@dataclass(frozen=True)
class RectangleFootprint:
    """A rectangle in the plane of motion, at one time or at many.

    Attributes:
        centre: (x, y) (..., 2) [m].
        half: Half its width and height, along its own axes [m].
        angle: Its first axis from the x axis, anticlockwise (...) [rad].
    """

    centre: Array
    half: tuple[float, float]
    angle: float | Array

    @property
    def reach(self) -> float:
        return math.hypot(*self.half)

    @property
    def corners(self) -> Array:
        """Its four corners (..., 4, 2) [m], anticlockwise."""
        c, s = np.cos(self.angle)[..., None], np.sin(self.angle)[..., None]
        x = np.array((1.0, -1.0, -1.0, 1.0)) * self.half[0]
        y = np.array((1.0, 1.0, -1.0, -1.0)) * self.half[1]
        world = np.stack((x * c - y * s, x * s + y * c), axis=-1)
        return world + np.asarray(self.centre)[..., None, :]

    def local(self, points: Array) -> tuple[Array, Array]:
        """Points (..., 2) [m] in its own frame: (X, Y) (...) along its axes [m]."""
        d = np.asarray(points) - self.centre
        c, s = np.cos(self.angle), np.sin(self.angle)
        return d[..., 0] * c + d[..., 1] * s, -d[..., 0] * s + d[..., 1] * c

    def distance(self, points: Array) -> Array:
        X, Y = self.local(points)
        x, y = np.abs(X) - self.half[0], np.abs(Y) - self.half[1]
        outside = np.hypot(np.maximum(x, 0.0), np.maximum(y, 0.0))
        return outside + np.minimum(np.maximum(x, y), 0.0)


Footprint = CircleFootprint | RectangleFootprint
GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


def segment_distance(footprint: Footprint, a: Array, b: Array) -> float:
    """The least `distance` of a footprint at one time over the segment from a to b (2,)
    [m]: a convex function along it (a convex shape's signed distance), minimised by
    golden-section search to 1e-12 of the segment."""
    lo, hi = 0.0, 1.0

    def at(s: float) -> float:
        return float(footprint.distance(a + s * (b - a)))

    while hi - lo > 1e-12:
        left, right = hi - GOLDEN * (hi - lo), lo + GOLDEN * (hi - lo)
        if at(left) <= at(right):
            hi = right
        else:
            lo = left
    return min(at(0.0), at(1.0), at((lo + hi) / 2))


@dataclass(frozen=True)
class Field:
    """A key of a kind's scenario-file table, and the dataclass field it fills.

    Attributes:
        key: The key, and the field's name.
        meaning: What it is, for messages ("width, height [m]").
        count: 1 for a number, 2 for a pair.
        positive: Whether each number must be > 0 (else any finite number).
        default: Its value when the table leaves it out; None: the table must give it.
    """

    key: str
    meaning: str
    count: int = 1
    positive: bool = False
    default: float | None = None


class Obstacle(ABC):
    """An obstacle of some kind (the module docstring says what a kind gives): a frozen
    dataclass with these two fields among its own, in the order its constructor takes.

    Attributes:
        name: Its key in scenario files, reports and contact records ("pillar").
        path: Where its centre is at each time (`controller.paths`).
    """

    kind: ClassVar[str]
    fields: ClassVar[tuple[Field, ...]]
    unit: ClassVar[str]  # what its W is measured in
    value: ClassVar[Callable[..., float]]
    curvature: ClassVar[Callable[..., float]]

    name: str
    path: Path

    def __post_init__(self) -> None:
        """The name, the path and each of `fields` checked: a kind's own checks come
        after this."""
        if not isinstance(self.name, str) or not _is_name(self.name):
            raise ParameterError(f"obstacle name {self.name!r} must be {NAME_CHARACTERS}")
        if not isinstance(self.path, Path):
            raise ParameterError(f"{self.name}: path must be a Path, got {self.path!r}")
        for field in self.fields:
            values = getattr(self, field.key)
            for value in values if field.count == 2 else (values,):
                require_finite(f"{field.key} of {self.name}", value)
                if field.positive and not value > 0.0:
                    raise ParameterError(f"{field.key} of {self.name} must be > 0, got {value!r}")

    @property
    def moving(self) -> bool:
        """Whether it moves (W depends on time)."""
        return self.speed > 0.0

    @property
    def speed(self) -> float:
        """The top speed of any of its points [m/s]: its centre's, unless it turns."""
        return self.path.speed

    @property
    def turning(self) -> tuple[float, float]:
        """Its angle at t = 0 [rad] and its constant rate [rad/s]: (0, 0) unless it
        turns, which the scene's mocap bodies follow."""
        return (0.0, 0.0)

    def covers(self, point: Array, margin: float, t: float | Array) -> BoolArray:
        """Whether a point (2,) [m] lies where a link's axis through it would have W <= 0,
        at each of times t (...): within `margin` of the footprint. A kind whose W keeps
        a wider berth than the footprint grown by the margin gives its own."""
        return np.asarray(self.footprint(t).distance(point) <= margin)

    @abstractmethod
    def parameters(self, margin: float) -> tuple[float, ...]:
        """Its row's numbers after the kind and the link, for a link whose axis must
        keep `margin` [m] (the link's radius plus a gap) off it."""

    @abstractmethod
    def footprint(self, t: float | Array) -> Footprint:
        """The shape it covers at time t [s], or at each of times t (...)."""

    @abstractmethod
    def level(self, margin: float, clearance: float) -> float:
        """W of a link `clearance` [m] beyond it (and `margin`), in W's unit."""

    @abstractmethod
    def describe(self) -> str:
        """Its size in words, for the avoidance functions' descriptions ("R = 0.2 m")."""


def _is_name(name: str) -> bool:
    return bool(name) and name[0].isascii() and name[0].isalpha() and name.isidentifier()


_KINDS: dict[str, type[Obstacle]] = {}


def register(cls: type[Obstacle]) -> type[Obstacle]:
    """Add an obstacle kind under `cls.kind` (usable as a class decorator).

    Raises:
        ParameterError: It is not an `Obstacle` class, its kind is taken, or its fields
            or functions are not what the module docstring says.
    """
    if not (isinstance(cls, type) and issubclass(cls, Obstacle)):
        raise ParameterError(f"an obstacle kind must be a subclass of Obstacle, got {cls!r}")
    kind = getattr(cls, "kind", None)
    if not isinstance(kind, str) or not _is_name(kind):
        raise ParameterError(f"{cls.__name__}.kind must be {NAME_CHARACTERS}, got {kind!r}")
    if kind in _KINDS and _KINDS[kind] is not cls:
        raise ParameterError(f"obstacle kind {kind!r} is taken by {_KINDS[kind].__name__}")
    for name in ("value", "curvature"):
        if not callable(getattr(cls, name, None)):
            raise ParameterError(f"{cls.__name__}.{name} must be a function")
    _check_fields(cls)
    _KINDS[kind] = cls
    _addresses.cache_clear()
    return cls


def _check_fields(cls: type[Obstacle]) -> None:
    """A frozen dataclass whose `fields` are its own, none a key every table has."""
    params = getattr(cls, "__dataclass_params__", None)
    if not dataclasses.is_dataclass(cls) or params is None or not params.frozen:
        raise ParameterError(f"{cls.__name__} must be a frozen dataclass")
    own = {f.name for f in dataclasses.fields(cls)}
    if not {"name", "path"} <= own:
        raise ParameterError(f"{cls.__name__} needs the fields name and path")
    fields = getattr(cls, "fields", None)
    if not isinstance(fields, tuple) or not all(isinstance(f, Field) for f in fields):
        raise ParameterError(f"{cls.__name__}.fields must be a tuple of Field")
    keys = [f.key for f in fields]
    for field in fields:
        if field.key not in own or field.key in SHARED_KEYS or keys.count(field.key) > 1:
            raise ParameterError(
                f"{cls.__name__}: field {field.key!r} must be one of its dataclass fields, "
                f"once, none of {', '.join(SHARED_KEYS)}"
            )
        if field.count not in (1, 2):
            raise ParameterError(f"{cls.__name__}: field {field.key!r} has count 1 or 2")


def kinds() -> tuple[str, ...]:
    """The registered kinds, by name (a row's `KIND` is a kind's place in the order they
    were registered, `kind_index`)."""
    return tuple(sorted(_KINDS))


def kind_named(kind: str) -> type[Obstacle]:
    """The class registered under `kind`.

    Raises:
        ParameterError: None is; the message lists those that are.
    """
    if kind not in _KINDS:
        raise ParameterError(f"obstacle kind {kind!r}; registered: {', '.join(kinds())}")
    return _KINDS[kind]


def kind_index(cls: type[Obstacle]) -> int:
    """The place of a registered kind, which a row's `KIND` column holds.

    Raises:
        ParameterError: `cls` is not the class registered under its kind (a subclass
            may change what its compiled functions would be given).
    """
    if kind_named(cls.kind) is not cls:
        raise ParameterError(f"{cls.__name__} is not registered: register it, kind {cls.kind!r}")
    return list(_KINDS.values()).index(cls)


def addresses(table: Array) -> Array:
    """Where the `value` and `curvature` of each kind an obstacle table (k, 16) holds are
    compiled in this process (K, 2), in registry order, for `value_at` and `curvature_at`
    (float64 holds a user-space address exactly); zeros for the kinds it holds none of,
    which are not compiled for it (a run without boxes compiles no box code)."""
    # The kinds as the table's floats: a law on one state asks at every evaluation.
    return _addresses(frozenset(np.asarray(table)[:, KIND].tolist()))


@functools.cache
def _addresses(held: frozenset[float]) -> Array:
    out = np.zeros((len(_KINDS), 2))
    for i, cls in enumerate(_KINDS.values()):
        if float(i) in held:
            out[i] = _address(cls.value, VALUE), _address(cls.curvature, CURVATURE)
    return out


def _address(function: Callable[..., Any], signature: Any) -> float:
    address = _get_jit_address(compiled_at(function, signature, True), signature)
    if float(address) != address or address >= 2**53:  # never on a 48-bit address space
        raise ParameterError(f"compiled code at {address:#x}, beyond what float64 holds")
    return float(address)
