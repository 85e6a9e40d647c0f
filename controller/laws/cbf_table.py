"""The CBF law's gains and its table: the arrays its compiled functions read
(`controller.laws.cbf_compiled`), laid out once from the law's parameters, the arm and
its avoidance functions."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from controller.avoidance import AvoidanceFunction, affine_arrays
from controller.compiled import feature_count
from controller.obstacles import CompiledFamilies, addresses
from controller.params import (
    ArmGeometry,
    ParameterError,
    Target,
    require_per_joint,
    require_positive,
)
from controller.types import Array


@dataclass(frozen=True)
class CbfGains:
    """Gains of the CBF law.

    Attributes:
        kp: Stiffness of the nominal attractor, one per joint [1/s^2 per m of task error].
        kd: Damping of the nominal attractor, one per joint [1/s].
        k0: Barrier gain on h [1/s^2].
        k1: Barrier gain on h' [1/s]; k1^2 >= 4 k0 (real, negative roots).
    """

    kp: tuple[float, ...]
    kd: tuple[float, ...]
    k0: float
    k1: float

    def __post_init__(self) -> None:
        require_per_joint("CBF gain kp", self.kp)
        require_per_joint("CBF gain kd", self.kd)
        if len(self.kp) != len(self.kd):
            raise ParameterError(
                f"CBF gains kp and kd need one value per joint each, got {len(self.kp)} "
                f"and {len(self.kd)}"
            )
        for name, value in (("k0", self.k0), ("k1", self.k1)):
            require_positive(f"CBF gain {name}", value)
        if self.k1**2 < 4 * self.k0:
            raise ParameterError(
                f"CBF gains need k1^2 >= 4 k0 (real roots), got k0 = {self.k0}, k1 = {self.k1}"
            )


class CbfTable(NamedTuple):
    """A CBF law as arrays for compiled code (`cbf_one`'s first argument, a named tuple
    in numba too).

    Attributes:
        A: Coefficients of the affine barriers (ka, 4n) (`controller.compiled.affine_one`).
        offset: Their offsets (ka,).
        Ob: Rows of the obstacles' barriers (ko, 16) (`controller.obstacles.rows`).
        kinds: The obstacle kinds' compiled functions in this process (K, 2)
            (`controller.obstacles.kind.addresses`).
        order: Where each barrier's terms are among the affine ones then the obstacles'
            (k,), k = ka + ko, int64 (in the law's kernel, float64 views of its data):
            barrier i is row order[i].
        gains: (x*, y* [m], K_p (n) [1/s^2], K_d (n) [1/s], l_1..l_n [m], k0 [1/s^2],
            k1 [1/s]) (3n + 4,).
    """

    A: Array
    offset: Array
    Ob: Array
    kinds: Array
    order: NDArray[np.int64]
    gains: Array


def cbf_table(
    geometry: ArmGeometry,
    target: Target,
    gains: CbfGains,
    barriers: Sequence[AvoidanceFunction],
) -> CbfTable:
    """A CBF law's arrays, for the two families whose rows are compiled here.

    Raises:
        ParameterError: A barrier is neither an `AffineAvoidance` nor an `ObstacleAvoidance`
            (a subclass neither: it may change `evaluate`, and c_i with it), or is of
            another arm; the gains are not one per joint.
    """
    n = geometry.joints
    families = CompiledFamilies.of(barriers)
    if families.others:
        f = families.others[0]
        raise ParameterError(
            f"the CBF law needs affine or obstacle avoidance functions (AffineAvoidance, "
            f"ObstacleAvoidance); '{f.name}' is a {type(f).__name__}"
        )
    for f in families.affine:
        if f.joints != n:
            raise ParameterError(
                f"barrier {f.name} is of an arm of {f.joints} joints, the arm has {n}"
            )
    for d in families.obstacles:
        if d.lengths != geometry.lengths:  # its rows use the filter's lengths
            raise ParameterError(
                f"barrier {d.name} is of an arm of links {d.lengths} m, the arm's "
                f"are {geometry.lengths} m"
            )
    if len(gains.kp) != n:
        raise ParameterError(
            f"CBF gains kp, kd need one value per joint ({n}), got {len(gains.kp)}"
        )
    A, offset = affine_arrays(list(families.affine))
    return CbfTable(
        A.reshape(-1, feature_count(n)),
        offset,
        families.table,
        addresses(families.table),
        families.order,
        np.array(
            (target.x, target.y, *gains.kp, *gains.kd, *geometry.lengths, gains.k0, gains.k1),
            np.float64,
        ),
    )
