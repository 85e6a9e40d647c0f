"""The paper's avoidance functions W1..W10 (section 5.1, Tables II-IV), generalised to n
links, with the margins of the thickness-aware variant: each an `AffineAvoidance`
(`controller.avoidance`) made by a readable factory (`end_effector_half_plane`,
`link_end_half_plane`, `joint_bound`, `abs_joint_bound`)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from controller.avoidance import AffineAvoidance, AvoidanceFunction
from controller.compiled import feature_count
from controller.params import (
    ArmGeometry,
    ParameterError,
    Rectangle,
    require_finite,
)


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
