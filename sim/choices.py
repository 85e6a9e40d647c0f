"""The types every part of `sim` shares: the array aliases, and the allowed values of a
run's mode, MuJoCo integrator and avoidance variant as `Literal` types, from which the
command line takes its `choices` (`typing.get_args`), so that each is stated once."""

from __future__ import annotations

from typing import Literal, get_args

import numpy as np
from numpy.typing import NDArray

from controller.types import Array

# Array is the controller's: one alias everywhere.
__all__ = [
    "INTEGRATORS",
    "MODES",
    "VARIANTS",
    "Array",
    "BoolArray",
    "Integrator",
    "Mode",
    "Variant",
]

BoolArray = NDArray[np.bool_]
Mode = Literal["kinematic", "dynamic"]
Integrator = Literal["euler", "implicitfast", "rk4"]
Variant = Literal["paper", "clearance"]
MODES: tuple[Mode, ...] = get_args(Mode)
INTEGRATORS: tuple[Integrator, ...] = get_args(Integrator)
VARIANTS: tuple[Variant, ...] = get_args(Variant)
