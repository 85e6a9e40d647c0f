"""Small immutable parameter objects, validated on construction."""

from __future__ import annotations

import math
from dataclasses import dataclass


class ParameterError(ValueError):
    """A parameter is outside the range the controller is defined for."""


def require_positive(name: str, value: float) -> None:
    """Raise `ParameterError` unless `value` is a finite number > 0."""
    if not isinstance(value, int | float) or isinstance(value, bool):
        raise ParameterError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value) or value <= 0.0:
        raise ParameterError(f"{name} must be a finite number > 0, got {value!r}")


def require_finite(name: str, value: float) -> None:
    """Raise `ParameterError` unless `value` is a finite number."""
    if not isinstance(value, int | float) or isinstance(value, bool):
        raise ParameterError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ParameterError(f"{name} must be finite, got {value!r}")


@dataclass(frozen=True)
class ArmGeometry:
    """Link lengths of the two-link planar arm, shoulder at the origin.

    Attributes:
        l1: Length of link 1, shoulder to elbow [m].
        l2: Length of link 2, elbow to end-effector [m].
    """

    l1: float
    l2: float

    def __post_init__(self) -> None:
        require_positive("l1", self.l1)
        require_positive("l2", self.l2)

    @property
    def reach(self) -> float:
        """Largest shoulder-to-end-effector distance, l1 + l2 [m]."""
        return self.l1 + self.l2

    @property
    def inner_reach(self) -> float:
        """Smallest shoulder-to-end-effector distance, |l1 - l2| [m]."""
        return abs(self.l1 - self.l2)


@dataclass(frozen=True)
class Target:
    """Planar target (p1, p2) of the end-effector [m]."""

    x: float
    y: float

    def __post_init__(self) -> None:
        require_finite("target x", self.x)
        require_finite("target y", self.y)


@dataclass(frozen=True)
class Rectangle:
    """The workspace 0 < x < a, 0 < y < b of Scenario 2, shoulder at its corner (0, 0).

    Attributes:
        a: Position of the right wall, x = a [m].
        b: Position of the roof, y = b [m].
    """

    a: float
    b: float

    def __post_init__(self) -> None:
        require_positive("rectangle a", self.a)
        require_positive("rectangle b", self.b)


@dataclass(frozen=True)
class Gains:
    """Convergence parameters alpha_1, alpha_2 [1/s] of u = -alpha * w - G."""

    alpha1: float
    alpha2: float

    def __post_init__(self) -> None:
        require_positive("alpha1", self.alpha1)
        require_positive("alpha2", self.alpha2)
