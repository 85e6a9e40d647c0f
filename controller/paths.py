"""Where an obstacle is at time t: the paths its centre can follow.

Every path is one case of the closed form

    c(t) = a + v t + r (cos(omega t + phase), sin(omega t + phase))

written once in compiled code (`controller.compiled.path_one`, which also gives c' and
c''), so that the law, the physics loop and the scenes place a moving obstacle by the same
arithmetic. A path is a frozen dataclass that gives its seven `coefficients`
(a_x, a_y, v_x, v_y, r, omega, phase) of that form:

- `Fixed`: c(t) = a, an obstacle that does not move;
- `Drift`: c(t) = a + v t, a constant velocity;
- `Orbit`: c(t) = o + r (cos(2 pi t / T + phase), sin(2 pi t / T + phase)), a circle
  run anticlockwise with period T.

A new path is a subclass of `Path` with its `coefficients` (any sum of a line and a
circle), registered in `PATHS` under the key a scenario file names; a path outside that
family needs a case of its own in `path_one`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from controller.compiled import path_rows
from controller.params import ParameterError, require_finite, require_positive
from controller.types import Array

COEFFICIENTS = ("a_x", "a_y", "v_x", "v_y", "r", "omega", "phase")


def _require_point(name: str, point: tuple[float, float]) -> None:
    if not isinstance(point, tuple) or len(point) != 2:
        raise ParameterError(f"{name} must be two numbers (x, y) [m], got {point!r}")
    for value in point:
        require_finite(name, value)


class Path(ABC):
    """The centre c(t) of an obstacle, for t >= 0 [m]."""

    @property
    @abstractmethod
    def coefficients(self) -> tuple[float, ...]:
        """(a_x, a_y, v_x, v_y, r, omega, phase) of the module's closed form."""

    @property
    @abstractmethod
    def speed(self) -> float:
        """The largest |c'(t)| over all t [m/s]."""

    @property
    def moving(self) -> bool:
        """Whether c depends on t."""
        return self.speed > 0.0

    def position(self, t: float | Array) -> Array:
        """c(t) (..., 2) [m] at times t (...) [s]."""
        return self.state(t)[..., 0, :]

    def state(self, t: float | Array) -> Array:
        """c, c' and c'' at times t (...): (..., 3, 2) [m, m/s, m/s^2]."""
        times = np.asarray(t, dtype=np.float64)
        out = np.empty((times.size, 3, 2))
        path_rows(np.array(self.coefficients, np.float64), times.reshape(-1), out)
        return out.reshape(*times.shape, 3, 2)


@dataclass(frozen=True)
class Fixed(Path):
    """An obstacle that stays at `centre` [m]."""

    centre: tuple[float, float]

    def __post_init__(self) -> None:
        _require_point("centre", self.centre)

    @property
    def coefficients(self) -> tuple[float, ...]:
        return (*self.centre, 0.0, 0.0, 0.0, 0.0, 0.0)

    @property
    def speed(self) -> float:
        return 0.0


@dataclass(frozen=True)
class Drift(Path):
    """c(t) = start + velocity t: a constant velocity.

    Attributes:
        start: c(0) [m].
        velocity: c' [m/s].
    """

    start: tuple[float, float]
    velocity: tuple[float, float]

    def __post_init__(self) -> None:
        _require_point("centre", self.start)
        _require_point("velocity", self.velocity)

    @property
    def coefficients(self) -> tuple[float, ...]:
        return (*self.start, *self.velocity, 0.0, 0.0, 0.0)

    @property
    def speed(self) -> float:
        return math.hypot(*self.velocity)


@dataclass(frozen=True)
class Orbit(Path):
    """c(t) = centre + radius (cos theta, sin theta), theta = 2 pi t / period + phase:
    a circle run anticlockwise.

    Attributes:
        centre: The circle's centre [m].
        radius: Its radius [m].
        period: Time of one turn [s].
        phase: theta at t = 0 [rad].
    """

    centre: tuple[float, float]
    radius: float
    period: float
    phase: float = 0.0

    def __post_init__(self) -> None:
        _require_point("orbit.centre", self.centre)
        require_positive("orbit.radius", self.radius)
        require_positive("orbit.period", self.period)
        require_finite("orbit phase", self.phase)

    @classmethod
    def through(
        cls, start: tuple[float, float], centre: tuple[float, float], period: float
    ) -> Orbit:
        """The orbit about `centre` that passes through `start` at t = 0."""
        dx, dy = start[0] - centre[0], start[1] - centre[1]
        radius = math.hypot(dx, dy)
        if not radius > 0.0:
            raise ParameterError("an obstacle on an orbit must start off the orbit's centre")
        return cls(centre, radius, period, math.atan2(dy, dx))

    @property
    def coefficients(self) -> tuple[float, ...]:
        return (*self.centre, 0.0, 0.0, self.radius, 2 * math.pi / self.period, self.phase)

    @property
    def speed(self) -> float:
        return 2 * math.pi * self.radius / self.period


# The paths a scenario file can name (`[[obstacle]]`): a `velocity` key or an `orbit`
# table picks the moving ones; neither, `Fixed`.
PATHS: dict[str, type[Path]] = {"fixed": Fixed, "velocity": Drift, "orbit": Orbit}
