"""What every part of `sim` shares: array types, the allowed values of modes and
settings, defaults with their units, the project's folders, and the checks of numbers.

One home for each, so that a default or an allowed value is stated once: the command
line takes its `choices` from the `Literal` types here (`typing.get_args`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal, get_args

import numpy as np
from numpy.typing import NDArray

from controller.types import Array
from sim.errors import SimError

__all__ = ["Array", "BoolArray"]  # Array is the controller's: one alias everywhere

BoolArray = NDArray[np.bool_]

Mode = Literal["kinematic", "dynamic"]
Integrator = Literal["euler", "implicitfast", "rk4"]
Variant = Literal["paper", "clearance"]
MODES: tuple[Mode, ...] = get_args(Mode)
INTEGRATORS: tuple[Integrator, ...] = get_args(Integrator)
VARIANTS: tuple[Variant, ...] = get_args(Variant)

ROOT = Path(__file__).resolve().parent.parent
MODELS_DIR = ROOT / "models"
RENDERS = ROOT / "renders"

OUTPUT_STEP = 0.01  # [s]: trajectories are sampled this often
REACH_TOLERANCE = 0.01  # [m]: a run that ends this near the target has reached it
REACH_TOLERANCES = (0.05, REACH_TOLERANCE)  # [m]: the times to reach a report gives


def is_number(value: object) -> bool:
    """True for a finite int or float (bool excluded: TOML's `true` is no number)."""
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def is_positive(value: object) -> bool:
    """True for a finite number > 0."""
    return is_number(value) and value > 0  # type: ignore[operator]


def is_whole(value: object, smallest: int) -> bool:
    """True for an int (bool excluded) >= `smallest`."""
    return isinstance(value, int) and not isinstance(value, bool) and value >= smallest


def require_positive(name: str, value: object, error: type[Exception] = SimError) -> float:
    """`value` as a float, or `error` saying in one line that it must be a number > 0."""
    if not is_positive(value):
        raise error(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)  # type: ignore[arg-type]


def require_whole(
    name: str, value: object, smallest: int, error: type[Exception] = SimError
) -> int:
    """`value` as an int, or `error` saying in one line that it must be whole, >= smallest."""
    if not is_whole(value, smallest):
        raise error(f"{name} must be a whole number >= {smallest}, got {value!r}")
    return int(value)  # type: ignore[call-overload]
