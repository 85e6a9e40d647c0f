"""The avoidance functions of obstacles, whatever their kinds: one per link and obstacle,
evaluated by the kind's compiled code (`controller.obstacles.kind`, `rows`).

W of link k against an obstacle is the kind's (its module docstring gives it, with its
derivatives and smoothness); `ObstacleAvoidance` holds the pair and its margin, and its
row of the compiled table. `CompiledFamilies` sorts a law's functions into the two
families compiled code evaluates: the affine ones and the obstacles'.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import NDArray

from controller.avoidance import (
    AffineAvoidance,
    AvoidanceFunction,
    AvoidanceValue,
    GroupEvaluator,
)
from controller.kinematics import rows
from controller.obstacles.kind import (
    MAX_PARAMETERS,
    OBSTACLE_COLUMNS,
    Obstacle,
    addresses,
    kind_index,
)
from controller.obstacles.rows import obstacle_rows
from controller.params import ArmGeometry, ParameterError, require_finite
from controller.types import Array


def function_name(obstacle: str, link: int) -> str:
    """The avoidance function of link `link` (from 1) and an obstacle: "pillar_link2"."""
    return f"{obstacle}_link{link}"


@dataclass(frozen=True)
class ObstacleAvoidance(AvoidanceFunction):
    """W of one link and one obstacle, the obstacle's kind's.

    Attributes:
        name: Key of the function (`function_name`).
        description: The obstacle in words.
        obstacle: The obstacle.
        link: The link, counted from 1.
        lengths: The arm's link lengths (l_1, ..., l_n) [m].
        margin: The link's radius plus a gap, which W keeps off the obstacle [m].
    """

    name: str
    description: str
    obstacle: Obstacle
    link: int
    lengths: tuple[float, ...]
    margin: float = 0.0

    def __post_init__(self) -> None:
        ArmGeometry(self.lengths)
        if not 1 <= self.link <= len(self.lengths):
            raise ParameterError(
                f"{self.name}: link {self.link} of an arm of {len(self.lengths)} links"
            )
        require_finite(f"margin of {self.name}", self.margin)
        if self.margin < 0.0:
            raise ParameterError(f"margin of {self.name} must be >= 0, got {self.margin!r}")
        parameters = self.obstacle.parameters(self.margin)
        if len(parameters) > MAX_PARAMETERS:
            raise ParameterError(
                f"{self.name}: a {self.obstacle.kind} gives {len(parameters)} parameters; "
                f"a row holds {MAX_PARAMETERS}"
            )

    @property
    def unit(self) -> str:  # type: ignore[override]
        """What W is measured in: the obstacle kind's."""
        return self.obstacle.unit

    @property
    def joints(self) -> int:
        """Number of joints n of the arm."""
        return len(self.lengths)

    @property
    def moving(self) -> bool:
        return self.obstacle.moving

    @property
    def row(self) -> tuple[float, ...]:
        """The function's row of the compiled table (`controller.obstacles.kind`)."""
        parameters = self.obstacle.parameters(self.margin)
        padding = (0.0,) * (MAX_PARAMETERS - len(parameters))
        return (kind_index(type(self.obstacle)), self.link - 1, *parameters, *padding)

    def level(self, clearance: float) -> float:
        """W at `clearance` [m] beyond the obstacle and the margin (`Obstacle.level`)."""
        return self.obstacle.level(self.margin, clearance)

    def evaluate(self, p: Array, q: Array, t: float | Array = 0.0) -> AvoidanceValue:
        return ObstacleAvoidance.group_evaluator([self])(p, q, t)

    def rate(self, q: Array, t: float | Array = 0.0) -> Array:
        """dW/dt at fixed q (..., 1) [W's unit per second]."""
        return obstacle_values(obstacle_table([self]), self.lengths, q, t)[1]

    @classmethod
    def group_evaluator(cls, functions: Sequence[AvoidanceFunction]) -> GroupEvaluator:
        own = [f for f in functions if isinstance(f, ObstacleAvoidance)]
        Ob, lengths = obstacle_table(own), own[0].lengths

        def evaluate_all(p: Array, q: Array, t: float | Array = 0.0) -> AvoidanceValue:
            value, _ = obstacle_values(Ob, lengths, q, t, np.shape(p)[:-1])
            return value

        return evaluate_all


def obstacle_table(functions: Sequence[ObstacleAvoidance]) -> Array:
    """Ob (k, 16) of obstacle functions of one arm, in order.

    Raises:
        ParameterError: The functions are of arms of different lengths.
    """
    if len({f.lengths for f in functions}) > 1:
        raise ParameterError("obstacle functions of different arms cannot be evaluated together")
    return np.array([f.row for f in functions], np.float64).reshape(-1, OBSTACLE_COLUMNS)


def obstacle_values(
    Ob: Array, lengths: tuple[float, ...], q: Array, t: float | Array, batch: tuple[int, ...] = ()
) -> tuple[AvoidanceValue, Array]:
    """W, its gradients and dW/dt (..., k) of the rows of Ob at q (..., n), times t.

    Evaluated by `controller.obstacles.rows.obstacle_one`, the code the compiled laws use.
    """
    n = len(lengths)
    shape = np.broadcast_shapes(batch, np.shape(q)[:-1], np.shape(t))
    Q = rows(q, shape, n)
    T = np.ascontiguousarray(np.broadcast_to(np.asarray(t, np.float64), shape)).reshape(-1)
    k, r = Ob.shape[0], Q.shape[0]
    W, GQ, WT = np.empty((r, k)), np.empty((r, k, n)), np.empty((r, k))
    obstacle_rows(Ob, addresses(Ob), np.array(lengths, np.float64), Q, T, W, GQ, WT)
    value = AvoidanceValue(
        W.reshape(*shape, k), np.zeros((*shape, k, 2)), GQ.reshape(*shape, k, n)
    )
    return value, WT.reshape(*shape, k)


@dataclass(frozen=True)
class CompiledFamilies:
    """Avoidance functions sorted into the two families compiled code evaluates.

    Only the classes themselves count: a subclass may change `evaluate`, and the compiled
    rows would no longer be its values.

    Attributes:
        affine: The `AffineAvoidance` functions, in order.
        obstacles: The `ObstacleAvoidance` functions, in order.
        order: Where each compiled function's row is among the affine ones then the
            obstacles': the i-th of them in the given order is row order[i] (with no
            `others`, function i is row order[i]).
        others: The functions of neither class, in order (none compiled).
    """

    affine: tuple[AffineAvoidance, ...]
    obstacles: tuple[ObstacleAvoidance, ...]
    order: NDArray[np.int64]
    others: tuple[AvoidanceFunction, ...]

    @classmethod
    def of(cls, functions: Sequence[AvoidanceFunction]) -> CompiledFamilies:
        """The families of `functions`."""
        affine = [i for i, f in enumerate(functions) if type(f) is AffineAvoidance]
        own = [i for i, f in enumerate(functions) if type(f) is ObstacleAvoidance]
        others = [f for f in functions if type(f) not in (AffineAvoidance, ObstacleAvoidance)]
        order = np.array([*affine, *own], np.int64)
        return cls(
            tuple(cast(AffineAvoidance, functions[i]) for i in affine),
            tuple(cast(ObstacleAvoidance, functions[i]) for i in own),
            np.argsort(order).astype(np.int64),
            tuple(others),
        )

    @property
    def in_row_order(self) -> bool:
        """Whether every function is compiled, the affine ones first."""
        return not self.others and bool(np.all(self.order == np.arange(len(self.order))))

    @property
    def table(self) -> Array:
        """The obstacles' rows, Ob (ko, 16)."""
        return obstacle_table(self.obstacles)


def obstacle_avoidance_functions(
    geometry: ArmGeometry, obstacles: Sequence[Obstacle], margin: float = 0.0
) -> dict[str, ObstacleAvoidance]:
    """Every link against every obstacle, obstacle by obstacle, link 1 first, keyed by
    name.

    Args:
        geometry: Link lengths.
        obstacles: The obstacles, of any kinds.
        margin: r + delta of the clearance variant; 0 for the paper's zero-thickness arm.
    """
    functions = [
        ObstacleAvoidance(
            function_name(obstacle.name, k),
            f"link {k} outside {'moving ' if obstacle.moving else ''}{obstacle.kind} "
            f"{obstacle.name} ({obstacle.describe()})",
            obstacle,
            k,
            geometry.lengths,
            margin,
        )
        for obstacle in obstacles
        for k in range(1, geometry.joints + 1)
    ]
    return {f.name: f for f in functions}
