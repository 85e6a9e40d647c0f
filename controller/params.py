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


MAX_LINKS = 12  # the most links an arm may have (a scenario with more is refused)


def require_per_joint(name: str, values: tuple[float, ...]) -> None:
    """Raise `ParameterError` unless `values` is a tuple of 2 to `MAX_LINKS` numbers > 0."""
    if not isinstance(values, tuple):
        raise ParameterError(f"{name} must be a tuple of numbers, got {values!r}")
    if not 2 <= len(values) <= MAX_LINKS:
        raise ParameterError(
            f"{name} must have 2 to {MAX_LINKS} values (one per joint), got {len(values)}"
        )
    for k, value in enumerate(values, start=1):
        require_positive(f"{name}[{k}]", value)


@dataclass(frozen=True)
class ArmGeometry:
    """Link lengths of a planar arm of n revolute joints, shoulder at the origin.

    Attributes:
        lengths: (l1, ..., ln): joint axis k to joint axis k + 1, the last to the
            end-effector [m]; 2 <= n <= `MAX_LINKS`.
    """

    lengths: tuple[float, ...]

    def __post_init__(self) -> None:
        require_per_joint("arm lengths", self.lengths)

    @property
    def joints(self) -> int:
        """Number of joints n."""
        return len(self.lengths)

    @property
    def reach(self) -> float:
        """Largest shoulder-to-end-effector distance, l1 + ... + ln [m]."""
        return sum(self.lengths)

    @property
    def inner_reach(self) -> float:
        """Smallest shoulder-to-end-effector distance [m]: the longest link less all the
        others, or 0 when the others can fold back onto it (|l1 - l2| for two links)."""
        k = self.lengths.index(max(self.lengths))
        others = self.lengths[:k] + self.lengths[k + 1 :]
        return max(0.0, self.lengths[k] - sum(others))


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
    """Convergence parameters (alpha_1, ..., alpha_n) [1/s] of u = -alpha * w - G."""

    alpha: tuple[float, ...]

    def __post_init__(self) -> None:
        require_per_joint("alpha", self.alpha)
