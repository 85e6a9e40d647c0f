"""Avoidance functions W_i: positive inside the allowed region, zero on an obstacle.

Each function gives its value and its gradients with respect to the end-effector position
p (..., 2) and the joint angles q (..., n), which is all the generic controller needs
(`controller.laws.lyapunov`). A user adds an obstacle by subclassing `AvoidanceFunction`.

The paper's W1..W10, and their generalisation to n links
(`controller.paper_avoidance`), are all affine in the features

    phi(p, q) = (p_x, p_y, q_1..q_n, |q_1|..|q_n|, cos phi_1, sin phi_1, ..,
                 cos phi_{n-1}, sin phi_{n-1}),       phi_j = q_1 + ... + q_j,

4 n of them (`feature_names`): for two links the paper's eight, (p_x, p_y, q1, q2, |q1|,
|q2|, cos q1, sin q1). The far end of link k < n, sum_{j<=k} l_j (cos phi_j, sin phi_j),
is linear in them with the lengths in the coefficients, and the end-effector is the
carried state p. So they are instances of one class, `AffineAvoidance`, made by readable
factories (`controller.paper_avoidance`). A group of affine functions evaluates in one compiled
routine for any n (`controller.compiled.affine_one`), which keeps the controller cheap
on a single state (a dynamic run calls it every physics step) and on large batches alike.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from controller.compiled import affine_rows, feature_count
from controller.kinematics import rows
from controller.params import (
    MAX_LINKS,
    ParameterError,
    require_finite,
)
from controller.types import Array, IndexArray

UNITS = ("m", "rad", "m^2")  # what an avoidance function of a user is measured in


def feature_names(n: int) -> tuple[str, ...]:
    """The 4 n affine features of an arm of n joints, in coefficient order."""
    return (
        "p_x",
        "p_y",
        *(f"q{k}" for k in range(1, n + 1)),
        *(f"|q{k}|" for k in range(1, n + 1)),
        *(f"{f} phi{k}" for k in range(1, n) for f in ("cos", "sin")),
    )


@dataclass(frozen=True)
class AvoidanceValue:
    """Values and gradients of k avoidance functions at a batch of states.

    Attributes:
        value: W (..., k) [m or rad].
        grad_p: dW/dp (..., k, 2).
        grad_q: dW/dq (..., k, n).
    """

    value: Array
    grad_p: Array
    grad_q: Array


class AvoidanceFunction(ABC):
    """An obstacle to avoid, modelled by a function W(p, q) > 0 on the allowed side.

    Subclasses have a `name` (a short key used in scenario files and reports) and a
    `description` (what the paper calls the obstacle), and implement `evaluate`.

    Attributes:
        unit: [m] or [rad]: what W is measured in ("m" or "rad"), so that a law with a
            distance per function (the potential field's influence distance) knows which.
    """

    name: str
    description: str
    unit: str = "m"

    @property
    def moving(self) -> bool:
        """Whether W depends on time (an obstacle that moves); False unless overridden."""
        return False

    @abstractmethod
    def evaluate(self, p: Array, q: Array, t: float | Array = 0.0) -> AvoidanceValue:
        """W and its gradients at p (..., 2), q (..., n) and time t [s] (one, or one per
        state), as a group of one (k = 1)."""

    @classmethod
    def group_evaluator(cls, functions: Sequence[AvoidanceFunction]) -> GroupEvaluator:
        """One callable that evaluates all `functions` (instances of `cls`) at once.

        The default stacks `evaluate` of each; a family of functions that can be
        evaluated together (see `AffineAvoidance`) overrides this.
        """

        def evaluate_all(p: Array, q: Array, t: float | Array = 0.0) -> AvoidanceValue:
            return _stacked([f.evaluate(p, q, t) for f in functions])

        return evaluate_all


GroupEvaluator = Callable[[Array, Array, float | Array], AvoidanceValue]


def _stacked(parts: Sequence[AvoidanceValue]) -> AvoidanceValue:
    """The values of several groups as one, in the order given."""
    return AvoidanceValue(
        np.concatenate([v.value for v in parts], axis=-1),
        np.concatenate([v.grad_p for v in parts], axis=-2),
        np.concatenate([v.grad_q for v in parts], axis=-2),
    )


@dataclass(frozen=True)
class AffineAvoidance(AvoidanceFunction):
    """W = a . phi(p, q) + c, with phi the 4 n features of `feature_names(n)`.

    dW/dp = (a_px, a_py); dW/dq = a . dphi/dq, where dphi/dq_m is 1 for q_m, sign q_m for
    |q_m|, and -sin phi_j for cos phi_j and cos phi_j for sin phi_j when m <= j (phi_j
    moves with every joint up to j). The |q_m| features are differentiable where
    q_m != 0, which is the domain W > 0 of the functions that use them.

    Attributes:
        name: Key of the function.
        description: The obstacle in words.
        coefficients: a, one per feature: 4 n for an arm of n joints (8 for two).
        offset: c.
        unit: [m] or [rad]: what W is measured in, "m" (positions) or "rad" (angles).
    """

    name: str
    description: str
    coefficients: tuple[float, ...]
    offset: float
    unit: str = "m"

    def __post_init__(self) -> None:
        count = len(self.coefficients)
        if count % 4 or not 2 <= count // 4 <= MAX_LINKS:
            raise ParameterError(
                f"{self.name}: need 4 n coefficients for n = 2..{MAX_LINKS} joints "
                f"(8 for two), got {count}"
            )
        for value in (*self.coefficients, self.offset):
            require_finite(f"coefficient of {self.name}", value)
        if self.unit not in UNITS:
            raise ParameterError(
                f"{self.name}: unit must be one of {', '.join(UNITS)}, got {self.unit!r}"
            )

    @property
    def joints(self) -> int:
        """Number of joints n of the arm the features are of."""
        return len(self.coefficients) // 4

    def evaluate(self, p: Array, q: Array, t: float | Array = 0.0) -> AvoidanceValue:
        return AffineAvoidance.group_evaluator([self])(p, q, t)

    @classmethod
    def group_evaluator(cls, functions: Sequence[AvoidanceFunction]) -> GroupEvaluator:
        A, c = affine_arrays(functions)  # type: ignore[arg-type]

        def evaluate_all(p: Array, q: Array, t: float | Array = 0.0) -> AvoidanceValue:
            return affine_values(A, c, p, q)  # the affine functions do not move

        return evaluate_all


def affine_arrays(functions: Sequence[AffineAvoidance]) -> tuple[Array, Array]:
    """A (k, 4n) and c (k,) of affine functions of one arm, in order.

    Raises:
        ParameterError: The functions are of arms of different numbers of joints.
    """
    joints = {f.joints for f in functions}
    if len(joints) > 1:
        raise ParameterError(
            f"affine avoidance functions of {sorted(joints)} joints cannot be evaluated together"
        )
    width = feature_count(joints.pop()) if joints else 0
    A = np.array([f.coefficients for f in functions], np.float64).reshape(len(functions), width)
    return A, np.array([f.offset for f in functions], np.float64)


def affine_values(A: Array, c: Array, p: Array, q: Array) -> AvoidanceValue:
    """W = A phi(p, q) + c for a stack of affine functions A (k, 4n), c (k,) at p
    (..., 2), q (..., n).

    Evaluated by `controller.compiled.affine_one`, the code the compiled law uses.

    Raises:
        ParameterError: q has not the n joints the coefficients are of.
    """
    n = q.shape[-1]
    if A.shape[1] != feature_count(n):
        raise ParameterError(
            f"affine avoidance functions of {A.shape[1] // 4} joints, joint angles of {n}"
        )
    shape = np.broadcast_shapes(p.shape[:-1], q.shape[:-1])
    P, Q = rows(p, shape, 2), rows(q, shape, n)
    k = A.shape[0]
    W, GP, GQ = np.empty((len(P), k)), np.empty((len(P), k, 2)), np.empty((len(P), k, n))
    affine_rows(A, c, P, Q, W, GP, GQ)
    return AvoidanceValue(W.reshape(*shape, k), GP.reshape(*shape, k, 2), GQ.reshape(*shape, k, n))


def grouped(
    functions: Sequence[AvoidanceFunction],
) -> tuple[tuple[GroupEvaluator, ...], IndexArray | None]:
    """The functions' evaluators, one per class (the functions of one class evaluate
    together), and the order of `evaluate_groups` that puts their stacked values back in
    the order of `functions` (None: already in it)."""
    by_class: dict[type[AvoidanceFunction], list[int]] = {}
    for i, f in enumerate(functions):
        by_class.setdefault(type(f), []).append(i)
    groups = tuple(
        cls.group_evaluator([functions[i] for i in indices]) for cls, indices in by_class.items()
    )
    stacked = [i for indices in by_class.values() for i in indices]
    order = None if stacked == list(range(len(stacked))) else np.argsort(stacked)
    return groups, order


def evaluate_groups(
    groups: Sequence[GroupEvaluator],
    order: IndexArray | None,
    p: Array,
    q: Array,
    t: float | Array = 0.0,
) -> AvoidanceValue:
    """The values of groups of avoidance functions at p, q and time t, stacked and put
    back in the order of the functions (`order` indexes the stacked ones; None: already
    in order)."""
    parts = [evaluate(p, q, t) for evaluate in groups]
    value = parts[0] if len(parts) == 1 else _stacked(parts)
    if order is None:
        return value
    return AvoidanceValue(
        value.value[..., order], value.grad_p[..., order, :], value.grad_q[..., order, :]
    )
