"""Obstacles in the plane of motion, of registered kinds, and the avoidance functions of
each link against them.

- `kind`: what a kind gives every layer (`Obstacle`), its footprints, the registry
  (`register`, `kind_named`) and the compiled door its functions are called through;
- `rows`: obstacle tables evaluated in compiled code, whatever their kinds;
- `functions`: the avoidance function of a link and an obstacle, and the families
  compiled code evaluates;
- `disc`, `box`: the built-in kinds, each one module registered on import.

Every other module of the package is imported here too, in the order of their names, so
that a kind written as a module of its own (its class decorated with `register`) is
registered for every command with no other change; the order is the same in every
process, and with it each kind's place in the compiled tables.
"""

import importlib
import pkgutil

from controller.obstacles.box import Box
from controller.obstacles.disc import Disc
from controller.obstacles.functions import (
    CompiledFamilies,
    ObstacleAvoidance,
    function_name,
    obstacle_avoidance_functions,
    obstacle_table,
    obstacle_values,
)
from controller.obstacles.kind import (
    OBSTACLE_COLUMNS,
    CircleFootprint,
    Field,
    Footprint,
    Obstacle,
    RectangleFootprint,
    addresses,
    kind_named,
    kinds,
    register,
    segment_distance,
)

__all__ = [
    "OBSTACLE_COLUMNS",
    "Box",
    "CircleFootprint",
    "CompiledFamilies",
    "Disc",
    "Field",
    "Footprint",
    "Obstacle",
    "ObstacleAvoidance",
    "RectangleFootprint",
    "addresses",
    "function_name",
    "kind_named",
    "kinds",
    "obstacle_avoidance_functions",
    "obstacle_table",
    "obstacle_values",
    "register",
    "segment_distance",
]

for _module in sorted(m.name for m in pkgutil.iter_modules(__path__)):
    importlib.import_module(f"{__name__}.{_module}")
