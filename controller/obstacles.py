"""Discs in the plane of motion, fixed or moving, and the avoidance functions of each link.

A disc of radius R whose centre follows a path c(t) (`controller.paths`) is kept off
every link k, the segment from x_k (the shoulder for k = 1) to x_(k+1), by

    W_k(q, t) = 1/2 (|c(t) - s*|^2 - (R + r + delta)^2),

s* the point of the link nearest c(t) (the segment parameter clamped to [0, 1]), r the
link's radius and delta a safety gap (both zero in the paper variant, which treats a
link as its axis). W_k > 0 exactly when the capsule of radius r + delta around the link
misses the disc. Its gradient in q, its rate dW/dt at fixed q and the compiled code that
evaluates them are `controller.compiled.disc_one`'s. W does not depend on the carried
end-effector state p, so the Lyapunov law's identity dV/dt = -sum alpha_k w_k^2 +
dV/dt|_q holds with the last term zero for a fixed disc.
"""

from __future__ import annotations

import re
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
from controller.compiled import DISC_COLUMNS, disc_rows
from controller.kinematics import rows
from controller.params import ArmGeometry, ParameterError, require_finite, require_positive
from controller.paths import Fixed, Path
from controller.types import Array

NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


@dataclass(frozen=True)
class Disc:
    """A disc obstacle.

    Attributes:
        name: Its key in scenario files, reports and contact records ("pillar").
        radius: R [m].
        path: Where its centre is at each time.
    """

    name: str
    radius: float
    path: Path

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not NAME.fullmatch(self.name):
            raise ParameterError(
                f"obstacle name {self.name!r} must be a letter, then letters, digits or '_'"
            )
        require_positive(f"radius of {self.name}", self.radius)

    @classmethod
    def fixed(cls, name: str, centre: tuple[float, float], radius: float) -> Disc:
        """A disc that stays at `centre` [m]."""
        return cls(name, radius, Fixed(centre))

    @property
    def moving(self) -> bool:
        """Whether the disc moves."""
        return self.path.moving


def disc_function_name(disc: str, link: int) -> str:
    """The avoidance function of link `link` (from 1) and a disc: "pillar_link2"."""
    return f"{disc}_link{link}"


@dataclass(frozen=True)
class DiscAvoidance(AvoidanceFunction):
    """W of one link and one disc (module docstring).

    Attributes:
        name: Key of the function (`disc_function_name`).
        description: The obstacle in words.
        disc: The disc.
        link: The link, counted from 1.
        lengths: The arm's link lengths (l_1, ..., l_n) [m].
        margin: r + delta, added to the disc's radius [m].
    """

    name: str
    description: str
    disc: Disc
    link: int
    lengths: tuple[float, ...]
    margin: float = 0.0
    unit: str = "m^2"

    def __post_init__(self) -> None:
        ArmGeometry(self.lengths)
        if not 1 <= self.link <= len(self.lengths):
            raise ParameterError(
                f"{self.name}: link {self.link} of an arm of {len(self.lengths)} links"
            )
        require_finite(f"margin of {self.name}", self.margin)
        if self.margin < 0.0:
            raise ParameterError(f"margin of {self.name} must be >= 0, got {self.margin!r}")

    @property
    def joints(self) -> int:
        """Number of joints n of the arm."""
        return len(self.lengths)

    @property
    def moving(self) -> bool:
        return self.disc.moving

    @property
    def row(self) -> tuple[float, ...]:
        """The function's row of the compiled table D (`controller.compiled.disc_one`)."""
        return (self.link - 1, self.disc.radius + self.margin, *self.disc.path.coefficients)

    def evaluate(self, p: Array, q: Array, t: float | Array = 0.0) -> AvoidanceValue:
        return DiscAvoidance.group_evaluator([self])(p, q, t)

    def rate(self, q: Array, t: float | Array = 0.0) -> Array:
        """dW/dt at fixed q (..., 1) [m^2/s]."""
        return disc_values(disc_table([self]), self.lengths, q, t)[1]

    @classmethod
    def group_evaluator(cls, functions: Sequence[AvoidanceFunction]) -> GroupEvaluator:
        discs = [f for f in functions if isinstance(f, DiscAvoidance)]
        D, lengths = disc_table(discs), discs[0].lengths

        def evaluate_all(p: Array, q: Array, t: float | Array = 0.0) -> AvoidanceValue:
            value, _ = disc_values(D, lengths, q, t, np.shape(p)[:-1])
            return value

        return evaluate_all


def disc_table(functions: Sequence[DiscAvoidance]) -> Array:
    """D (k, 9) of disc functions of one arm, in order.

    Raises:
        ParameterError: The functions are of arms of different lengths.
    """
    if len({f.lengths for f in functions}) > 1:
        raise ParameterError("disc functions of different arms cannot be evaluated together")
    return np.array([f.row for f in functions], np.float64).reshape(-1, DISC_COLUMNS)


@dataclass(frozen=True)
class CompiledFamilies:
    """Avoidance functions sorted into the two families compiled code evaluates.

    Only the classes themselves count: a subclass may change `evaluate`, and the compiled
    rows would no longer be its values.

    Attributes:
        affine: The `AffineAvoidance` functions, in order.
        discs: The `DiscAvoidance` functions, in order.
        order: Where each compiled function's row is among the affine ones then the
            discs: the i-th of them in the given order is row order[i] (with no
            `others`, function i is row order[i]).
        others: The functions of neither class, in order (none compiled).
    """

    affine: tuple[AffineAvoidance, ...]
    discs: tuple[DiscAvoidance, ...]
    order: NDArray[np.int64]
    others: tuple[AvoidanceFunction, ...]

    @classmethod
    def of(cls, functions: Sequence[AvoidanceFunction]) -> CompiledFamilies:
        """The families of `functions`."""
        affine = [i for i, f in enumerate(functions) if type(f) is AffineAvoidance]
        discs = [i for i, f in enumerate(functions) if type(f) is DiscAvoidance]
        others = [f for f in functions if type(f) not in (AffineAvoidance, DiscAvoidance)]
        rows = np.array([*affine, *discs], np.int64)
        return cls(
            tuple(cast(AffineAvoidance, functions[i]) for i in affine),
            tuple(cast(DiscAvoidance, functions[i]) for i in discs),
            np.argsort(rows).astype(np.int64),
            tuple(others),
        )

    @property
    def in_row_order(self) -> bool:
        """Whether every function is compiled, the affine ones first."""
        return not self.others and bool(np.all(self.order == np.arange(len(self.order))))


def disc_values(
    D: Array, lengths: tuple[float, ...], q: Array, t: float | Array, batch: tuple[int, ...] = ()
) -> tuple[AvoidanceValue, Array]:
    """W, its gradients and dW/dt (..., k) of the discs of D at q (..., n), times t.

    Evaluated by `controller.compiled.disc_one`, the code the compiled law uses.
    """
    n = len(lengths)
    shape = np.broadcast_shapes(batch, np.shape(q)[:-1], np.shape(t))
    Q = rows(q, shape, n)
    T = np.ascontiguousarray(np.broadcast_to(np.asarray(t, np.float64), shape)).reshape(-1)
    k, r = D.shape[0], Q.shape[0]
    W, GQ, WT = np.empty((r, k)), np.empty((r, k, n)), np.empty((r, k))
    disc_rows(D, np.array(lengths, np.float64), Q, T, W, GQ, WT)
    value = AvoidanceValue(
        W.reshape(*shape, k), np.zeros((*shape, k, 2)), GQ.reshape(*shape, k, n)
    )
    return value, WT.reshape(*shape, k)


def disc_avoidance_functions(
    geometry: ArmGeometry, discs: Sequence[Disc], margin: float = 0.0
) -> dict[str, DiscAvoidance]:
    """Every link against every disc, disc by disc, link 1 first, keyed by name.

    Args:
        geometry: Link lengths.
        discs: The obstacles.
        margin: r + delta of the clearance variant; 0 for the paper's zero-thickness arm.
    """
    functions = [
        DiscAvoidance(
            disc_function_name(disc.name, k),
            f"link {k} outside {'moving ' if disc.moving else ''}disc {disc.name} "
            f"(R = {disc.radius:g} m)",
            disc,
            k,
            geometry.lengths,
            margin,
        )
        for disc in discs
        for k in range(1, geometry.joints + 1)
    ]
    return {f.name: f for f in functions}
