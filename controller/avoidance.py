"""Avoidance functions W_i: positive inside the allowed region, zero on an obstacle.

Each function gives its value and its gradients with respect to the end-effector position
p (..., 2) and the joint angles q (..., 2), which is all the generic controller needs
(`controller.lyapunov`). A user adds an obstacle by subclassing `AvoidanceFunction`.

The paper's W1..W10 are all affine in the features

    phi(p, q) = (p_x, p_y, q1, q2, |q1|, |q2|, cos q1, sin q1),

so they are instances of one class, `AffineAvoidance`, made by four readable factories
(`end_effector_half_plane`, `elbow_half_plane`, `joint_bound`, `abs_joint_bound`). A group
of affine functions evaluates as one matrix product, which keeps the controller cheap on
a single state (a dynamic run calls it every physics step) and on large batches alike.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from controller.compiled import affine_rows
from controller.params import ArmGeometry, ParameterError, Rectangle, require_finite
from controller.types import Array

FEATURES = ("p_x", "p_y", "q1", "q2", "|q1|", "|q2|", "cos q1", "sin q1")
UNITS = ("m", "rad")  # what an avoidance function is measured in


@dataclass(frozen=True)
class AvoidanceValue:
    """Values and gradients of k avoidance functions at a batch of states.

    Attributes:
        value: W (..., k) [m or rad].
        grad_p: dW/dp (..., k, 2).
        grad_q: dW/dq (..., k, 2).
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

    @abstractmethod
    def evaluate(self, p: Array, q: Array) -> AvoidanceValue:
        """W and its gradients at p (..., 2), q (..., 2), as a group of one (k = 1)."""

    @classmethod
    def group_evaluator(cls, functions: Sequence[AvoidanceFunction]) -> GroupEvaluator:
        """One callable that evaluates all `functions` (instances of `cls`) at once.

        The default stacks `evaluate` of each; a family of functions that can be
        evaluated together (see `AffineAvoidance`) overrides this.
        """

        def evaluate_all(p: Array, q: Array) -> AvoidanceValue:
            parts = [f.evaluate(p, q) for f in functions]
            return AvoidanceValue(
                np.concatenate([v.value for v in parts], axis=-1),
                np.concatenate([v.grad_p for v in parts], axis=-2),
                np.concatenate([v.grad_q for v in parts], axis=-2),
            )

        return evaluate_all


GroupEvaluator = Callable[[Array, Array], AvoidanceValue]


@dataclass(frozen=True)
class AffineAvoidance(AvoidanceFunction):
    """W = a . phi(p, q) + c, with phi the features listed in `FEATURES`.

    dW/dp = (a_0, a_1);  dW/dq = a . dphi/dq, where dphi/dq is (1, 0) for q1, (0, 1) for
    q2, (sign q1, 0) for |q1|, (0, sign q2) for |q2|, (-sin q1, 0) for cos q1 and
    (cos q1, 0) for sin q1. The |q_j| features are differentiable where q_j != 0, which is
    the domain W > 0 of the functions that use them.

    Attributes:
        name: Key of the function.
        description: The obstacle in words.
        coefficients: a, one per feature.
        offset: c.
        unit: [m] or [rad]: what W is measured in, "m" (positions) or "rad" (angles).
    """

    name: str
    description: str
    coefficients: tuple[float, float, float, float, float, float, float, float]
    offset: float
    unit: str = "m"

    def __post_init__(self) -> None:
        if len(self.coefficients) != len(FEATURES):
            raise ParameterError(f"{self.name}: need {len(FEATURES)} coefficients")
        for value in (*self.coefficients, self.offset):
            require_finite(f"coefficient of {self.name}", value)
        if self.unit not in UNITS:
            raise ParameterError(
                f"{self.name}: unit must be one of {', '.join(UNITS)}, got {self.unit!r}"
            )

    def evaluate(self, p: Array, q: Array) -> AvoidanceValue:
        return AffineAvoidance.group_evaluator([self])(p, q)

    @classmethod
    def group_evaluator(cls, functions: Sequence[AvoidanceFunction]) -> GroupEvaluator:
        A = np.array([f.coefficients for f in functions], np.float64)  # type: ignore[attr-defined]
        c = np.array([f.offset for f in functions], np.float64)  # type: ignore[attr-defined]
        return lambda p, q: affine_values(A, c, p, q)


def affine_values(A: Array, c: Array, p: Array, q: Array) -> AvoidanceValue:
    """W = A phi(p, q) + c for a stack of affine functions A (k, 8), c (k,).

    Evaluated by `controller.compiled.affine_one`, the code the compiled law uses.
    """
    shape = np.broadcast_shapes(p.shape[:-1], q.shape[:-1])
    P = np.ascontiguousarray(np.broadcast_to(p, (*shape, 2)), dtype=np.float64).reshape(-1, 2)
    Q = np.ascontiguousarray(np.broadcast_to(q, (*shape, 2)), dtype=np.float64).reshape(-1, 2)
    k = A.shape[0]
    W, GP, GQ = np.empty((len(P), k)), np.empty((len(P), k, 2)), np.empty((len(P), k, 2))
    affine_rows(A, c, P, Q, W, GP, GQ)
    return AvoidanceValue(W.reshape(*shape, k), GP.reshape(*shape, k, 2), GQ.reshape(*shape, k, 2))


def _affine(
    name: str, description: str, offset: float, unit: str = "m", **coefficient: float
) -> AffineAvoidance:
    a = tuple(coefficient.get(f, 0.0) for f in ("px", "py", "q1", "q2", "aq1", "aq2", "c1", "s1"))
    return AffineAvoidance(name, description, a, offset, unit)  # type: ignore[arg-type]


def end_effector_half_plane(
    name: str, description: str, normal: tuple[float, float], offset: float
) -> AffineAvoidance:
    """W = n . p + c: the end-effector stays where n . p > -c [m]."""
    return _affine(name, description, offset, px=normal[0], py=normal[1])


def elbow_half_plane(
    name: str, description: str, l1: float, normal: tuple[float, float], offset: float
) -> AffineAvoidance:
    """W = n . e(q) + c with the elbow e(q) = l1 (cos q1, sin q1) [m]."""
    return _affine(name, description, offset, c1=l1 * normal[0], s1=l1 * normal[1])


def joint_bound(
    name: str, description: str, joint: int, sign: float, offset: float
) -> AffineAvoidance:
    """W = s q_j + c: a lower (s = +1) or upper (s = -1) bound on one joint angle [rad]."""
    return _affine(name, description, offset, "rad", **{("q1", "q2")[joint]: sign})


def abs_joint_bound(
    name: str, description: str, joint: int, sign: float, offset: float
) -> AffineAvoidance:
    """W = s |q_j| + c: the singular configurations q2 = 0 (s = 1, c = 0), +-pi [rad]."""
    return _affine(name, description, offset, "rad", **{("aq1", "aq2")[joint]: sign})


@dataclass(frozen=True)
class Margins:
    """Clearances added to the paper's zero-thickness avoidance functions.

    All zero gives the paper's literal W1..W10. The thickness-aware variant keeps a link
    of radius r, whose geometry starts at distance d0 from the shoulder axis, off the
    walls with a safety gap delta: end_effector = elbow = r + delta and
    link1_angle = asin((r + delta) / d0), since the root of link 1 is its point nearest
    the floor (d0 sin theta1) and the left wall (d0 cos theta1). Link 2 is a segment
    between the elbow and the end-effector, so keeping both ends off a straight wall
    keeps all of it off.

    Attributes:
        end_effector: Margin of W3..W6 [m].
        elbow: Margin of W9, W10 [m].
        link1_angle: Margin of W7, W8 [rad].
    """

    end_effector: float = 0.0
    elbow: float = 0.0
    link1_angle: float = 0.0

    def __post_init__(self) -> None:
        for name in ("end_effector", "elbow", "link1_angle"):
            value = getattr(self, name)
            require_finite(f"margin {name}", value)
            if value < 0.0:
                raise ParameterError(f"margin {name} must be >= 0, got {value!r}")


def paper_avoidance_functions(
    geometry: ArmGeometry, rectangle: Rectangle | None, margins: Margins | None = None
) -> dict[str, AvoidanceFunction]:
    """The paper's W1..W10 (section 5.1 and Tables II-IV), keyed by name, in its order.

    W1, W2 (singular configurations) always; W3..W10 only when there is a rectangle.

    Args:
        geometry: Link lengths.
        rectangle: Walls x = 0, x = a, floor y = 0 and roof y = b, or None.
        margins: Clearances subtracted from W3..W10; None for the literal functions.

    Returns:
        Name -> avoidance function.
    """
    m = margins or Margins()
    functions: list[AvoidanceFunction] = [
        abs_joint_bound("singular_zero", "W1 = |theta2|: singular theta2 = 0", 1, 1.0, 0.0),
        abs_joint_bound(
            "singular_pi", "W2 = pi - |theta2|: singular theta2 = +-pi", 1, -1.0, math.pi
        ),
    ]
    if rectangle is not None:
        a, b, e, k, l1 = rectangle.a, rectangle.b, m.end_effector, m.elbow, geometry.lengths[0]
        functions += [
            end_effector_half_plane(
                "ee_left_wall", "W3 = x1: end-effector, left wall", (1, 0), -e
            ),
            end_effector_half_plane(
                "ee_right_wall", "W4 = a - x1: end-effector, right wall", (-1, 0), a - e
            ),
            end_effector_half_plane("ee_floor", "W5 = x2: end-effector, floor", (0, 1), -e),
            end_effector_half_plane("ee_roof", "W6 = b - x2: end-effector, roof", (0, -1), b - e),
            joint_bound("link1_floor", "W7 = theta1: link 1, floor", 0, 1.0, -m.link1_angle),
            joint_bound(
                "link1_left_wall",
                "W8 = pi/2 - theta1: link 1, left wall",
                0,
                -1.0,
                math.pi / 2 - m.link1_angle,
            ),
            elbow_half_plane(
                "elbow_roof", "W9 = b - l1 sin theta1: elbow, roof", l1, (0, -1), b - k
            ),
            elbow_half_plane(
                "elbow_right_wall",
                "W10 = a - l1 cos theta1: elbow, right wall",
                l1,
                (-1, 0),
                a - k,
            ),
        ]
    return {f.name: f for f in functions}


def evaluate_groups(
    groups: Sequence[GroupEvaluator], order: Array | None, p: Array, q: Array
) -> AvoidanceValue:
    """The values of groups of avoidance functions at p, q, stacked and put back in the
    order of the functions (`order` indexes the stacked ones; None: already in order)."""
    parts = [evaluate(p, q) for evaluate in groups]
    if len(parts) == 1:
        value = parts[0]
    else:
        value = AvoidanceValue(
            np.concatenate([v.value for v in parts], axis=-1),
            np.concatenate([v.grad_p for v in parts], axis=-2),
            np.concatenate([v.grad_q for v in parts], axis=-2),
        )
    if order is None:
        return value
    return AvoidanceValue(
        value.value[..., order], value.grad_p[..., order, :], value.grad_q[..., order, :]
    )
