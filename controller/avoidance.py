"""Avoidance functions W_i: positive inside the allowed region, zero on an obstacle.

Each function gives its value and its gradients with respect to the end-effector position
p (..., 2) and the joint angles q (..., n), which is all the generic controller needs
(`controller.laws.lyapunov`). A user adds an obstacle by subclassing `AvoidanceFunction`.

The paper's W1..W10, and their generalisation to n links (`paper_avoidance_functions`),
are all affine in the features

    phi(p, q) = (p_x, p_y, q_1..q_n, |q_1|..|q_n|, cos phi_1, sin phi_1, ..,
                 cos phi_{n-1}, sin phi_{n-1}),       phi_j = q_1 + ... + q_j,

4 n of them (`feature_names`): for two links the paper's eight, (p_x, p_y, q1, q2, |q1|,
|q2|, cos q1, sin q1). The far end of link k < n, sum_{j<=k} l_j (cos phi_j, sin phi_j),
is linear in them with the lengths in the coefficients, and the end-effector is the
carried state p. So they are instances of one class, `AffineAvoidance`, made by readable
factories (`end_effector_half_plane`, `link_end_half_plane`, `elbow_half_plane`,
`joint_bound`, `abs_joint_bound`). A group of affine functions evaluates in one compiled
routine for any n (`controller.compiled.affine_one`), which keeps the controller cheap
on a single state (a dynamic run calls it every physics step) and on large batches alike.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from controller.compiled import affine_rows, feature_count
from controller.kinematics import rows
from controller.params import (
    MAX_LINKS,
    ArmGeometry,
    ParameterError,
    Rectangle,
    require_finite,
)
from controller.types import Array, IndexArray

UNITS = ("m", "rad", "m^2")  # what an avoidance function is measured in (m^2: discs)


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


def _affine(
    name: str, description: str, offset: float, unit: str, joints: int, a: dict[int, float]
) -> AffineAvoidance:
    """An affine function of `joints` joints whose nonzero coefficients are a (index: value)."""
    coefficients = tuple(a.get(i, 0.0) for i in range(feature_count(joints)))
    return AffineAvoidance(name, description, coefficients, offset, unit)


def end_effector_half_plane(
    name: str, description: str, normal: tuple[float, float], offset: float, joints: int = 2
) -> AffineAvoidance:
    """W = n . p + c: the end-effector (the carried state p) stays where n . p > -c [m]."""
    return _affine(name, description, offset, "m", joints, {0: normal[0], 1: normal[1]})


def link_end_half_plane(
    name: str,
    description: str,
    lengths: tuple[float, ...],
    normal: tuple[float, float],
    offset: float,
    joints: int = 2,
) -> AffineAvoidance:
    """W = n . e_k(q) + c for the far end of link k = len(lengths) < joints,
    e_k = sum_{j<=k} l_j (cos phi_j, sin phi_j) [m]; the elbow for k = 1.

    Args:
        lengths: (l_1, ..., l_k) [m].
        normal: n, pointing into the allowed side.
        offset: c [m].
        joints: Joints of the arm, n > k.
    """
    k = len(lengths)
    if not 1 <= k < joints:
        raise ParameterError(f"{name}: link {k} has no far end short of the end-effector")
    a: dict[int, float] = {}
    for j, length in enumerate(lengths):  # cos phi_{j+1}, sin phi_{j+1}
        a[2 + 2 * joints + 2 * j] = length * normal[0]
        a[2 + 2 * joints + 2 * j + 1] = length * normal[1]
    return _affine(name, description, offset, "m", joints, a)


def joint_bound(
    name: str, description: str, joint: int, sign: float, offset: float, joints: int = 2
) -> AffineAvoidance:
    """W = s q_j + c: a lower (s = +1) or upper (s = -1) bound on one joint angle
    (joint counted from 0) [rad]."""
    return _affine(name, description, offset, "rad", joints, {2 + joint: sign})


def abs_joint_bound(
    name: str, description: str, joint: int, sign: float, offset: float, joints: int = 2
) -> AffineAvoidance:
    """W = s |q_j| + c (joint counted from 0): the singular configurations q_j = 0
    (s = 1, c = 0), +-pi (s = -1, c = pi) [rad]."""
    return _affine(name, description, offset, "rad", joints, {2 + joints + joint: sign})


@dataclass(frozen=True)
class Margins:
    """Clearances added to the paper's zero-thickness avoidance functions.

    All zero gives the paper's literal W1..W10. The thickness-aware variant keeps links
    of radius r, link 1's geometry starting at distance d0 from the shoulder axis, off
    the walls with a safety gap delta: end_effector = elbow = r + delta and
    link1_angle = asin((r + delta) / d0), since the root of link 1 is its point nearest
    the floor (d0 sin theta1) and the left wall (d0 cos theta1). Every later link is a
    segment between two points the functions keep off each wall, so keeping both ends
    off a straight wall keeps all of it off.

    Attributes:
        end_effector: Margin of the end-effector's functions (W3..W6) [m].
        elbow: Margin of the far end of every link but the last (W9, W10 for two
            links; every p{k}_* for more) [m].
        link1_angle: Margin of link 1's angle bounds (W7, W8) [rad].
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


# The walls as (name, W in words, inward normal, offset from the rectangle's a and b).
_WALLS: tuple[tuple[str, str, tuple[float, float], Callable[[Rectangle], float]], ...] = (
    ("left_wall", "x", (1.0, 0.0), lambda r: 0.0),
    ("right_wall", "a - x", (-1.0, 0.0), lambda r: r.a),
    ("floor", "y", (0.0, 1.0), lambda r: 0.0),
    ("roof", "b - y", (0.0, -1.0), lambda r: r.b),
)


def paper_avoidance_functions(
    geometry: ArmGeometry, rectangle: Rectangle | None, margins: Margins | None = None
) -> dict[str, AvoidanceFunction]:
    """The paper's W1..W10 (section 5.1 and Tables II-IV) for n links, keyed by name.

    For two links exactly the paper's ten, in its order and by today's names. For n
    links, in this order:

    - the singular configurations of each joint k = 2..n, |theta_k| and pi - |theta_k|:
      `singular_zero`, `singular_pi` for two links, `singular_zero_{k}`,
      `singular_pi_{k}` for more;
    - with a rectangle, the end-effector p (the carried state) against the four walls:
      `ee_left_wall`, `ee_right_wall`, `ee_floor`, `ee_roof` for any n;
    - link 1's angle bounds `link1_floor` (theta1) and `link1_left_wall` (pi/2 -
      theta1), which keep it off the floor and the left wall (the shoulder sits at the
      rectangle's corner);
    - the far end of link 1 against the roof and the right wall: `elbow_roof`,
      `elbow_right_wall` for two links, `p1_roof`, `p1_right_wall` for more;
    - the far end of every link k = 2..n-1 against all four walls: `p{k}_left_wall`,
      `p{k}_right_wall`, `p{k}_floor`, `p{k}_roof`.

    A link is a segment between two of these points (or the shoulder) inside a convex
    room, so keeping the points inside keeps it inside.

    Args:
        geometry: Link lengths.
        rectangle: Walls x = 0, x = a, floor y = 0 and roof y = b, or None.
        margins: Clearances subtracted from the wall functions; None for the literal ones.

    Returns:
        Name -> avoidance function.
    """
    m, n = margins or Margins(), geometry.joints
    two = n == 2
    functions: list[AvoidanceFunction] = []
    for k in range(2, n + 1):
        suffix, (w1, w2) = ("", ("W1 = ", "W2 = ")) if two else (f"_{k}", ("", ""))
        functions += [
            abs_joint_bound(
                f"singular_zero{suffix}",
                f"{w1}|theta{k}|: singular theta{k} = 0",
                k - 1,
                1.0,
                0.0,
                n,
            ),
            abs_joint_bound(
                f"singular_pi{suffix}",
                f"{w2}pi - |theta{k}|: singular theta{k} = +-pi",
                k - 1,
                -1.0,
                math.pi,
                n,
            ),
        ]
    if rectangle is None:
        return {f.name: f for f in functions}
    for i, (wall, value, normal, offset) in enumerate(_WALLS):
        label = f"W{3 + i} = {value.replace('x', 'x1').replace('y', 'x2')}" if two else value
        functions.append(
            end_effector_half_plane(
                f"ee_{wall}",
                f"{label}: end-effector, {wall.replace('_', ' ')}",
                normal,
                offset(rectangle) - m.end_effector,
                n,
            )
        )
    w7, w8 = ("W7 = ", "W8 = ") if two else ("", "")
    functions += [
        joint_bound("link1_floor", f"{w7}theta1: link 1, floor", 0, 1.0, -m.link1_angle, n),
        joint_bound(
            "link1_left_wall",
            f"{w8}pi/2 - theta1: link 1, left wall",
            0,
            -1.0,
            math.pi / 2 - m.link1_angle,
            n,
        ),
    ]
    for k in range(1, n):
        walls = _WALLS[3:0:-2] if k == 1 else _WALLS  # link 1's: roof, right wall
        for wall, value, normal, offset in walls:
            if two:
                name = f"elbow_{wall}"
                which = "W9 = b - l1 sin theta1" if wall == "roof" else "W10 = a - l1 cos theta1"
                description = f"{which}: elbow, {wall.replace('_', ' ')}"
            else:
                name = f"p{k}_{wall}"
                description = f"{value} of the far end of link {k}: {wall.replace('_', ' ')}"
            functions.append(
                link_end_half_plane(
                    name,
                    description,
                    geometry.lengths[:k],
                    normal,
                    offset(rectangle) - m.elbow,
                    n,
                )
            )
    return {f.name: f for f in functions}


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
