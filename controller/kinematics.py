"""Planar two-link kinematics, on one state or on a batch (leading axes broadcast).

Angles follow the paper: theta1 of link 1 from the x axis, theta2 of link 2 relative to
link 1, both anticlockwise [rad]. Arrays of joint angles have shape (..., 2).
"""

from __future__ import annotations

import math

import numpy as np

from controller.compiled import fk_rows
from controller.params import ArmGeometry
from controller.types import Array


def forward_kinematics(geometry: ArmGeometry, q: Array) -> Array:
    """End-effector position, equation (1) of the paper.

    p = (l1 cos q1 + l2 cos(q1 + q2),  l1 sin q1 + l2 sin(q1 + q2))

    Args:
        geometry: Link lengths.
        q: Joint angles (..., 2) [rad].

    Returns:
        End-effector position (..., 2) [m].
    """
    Q = np.ascontiguousarray(q, dtype=np.float64).reshape(-1, 2)
    P = np.empty_like(Q)
    l1, l2 = geometry.lengths
    fk_rows(l1, l2, Q, P)  # the code the compiled loop uses
    return P.reshape(np.shape(q))


def elbow_position(geometry: ArmGeometry, q: Array) -> Array:
    """Elbow position e = l1 (cos q1, sin q1) (..., 2) [m]."""
    q1 = q[..., 0]
    return np.stack((geometry.lengths[0] * np.cos(q1), geometry.lengths[0] * np.sin(q1)), axis=-1)


def end_effector_jacobian(geometry: ArmGeometry, p: Array, q: Array) -> Array:
    """dp/dq in the form of the paper's equation (2), J(p, q) (..., 2, 2).

        J = [[-p_y, -l2 sin(q1 + q2)],
             [ p_x,  l2 cos(q1 + q2)]]

    It equals the Jacobian of `forward_kinematics` when p = FK(q). System (4) carries p
    as a state of its own and moves it with this J, so the controller uses it too: then
    dV/dt = -alpha1 w1^2 - alpha2 w2^2 holds exactly even when p starts off FK(q), as
    Table V's rounded initial state does.

    Args:
        geometry: Link lengths.
        p: End-effector position (..., 2) [m].
        q: Joint angles (..., 2) [rad].

    Returns:
        J with J[..., i, j] = dp_i / dq_j [m/rad].
    """
    q12 = q[..., 0] + q[..., 1]
    J = np.empty((*q.shape, 2))
    J[..., 0, 0] = -p[..., 1]
    J[..., 0, 1] = -geometry.lengths[1] * np.sin(q12)
    J[..., 1, 0] = p[..., 0]
    J[..., 1, 1] = geometry.lengths[1] * np.cos(q12)
    return J


def inverse_kinematics(geometry: ArmGeometry, p: Array) -> Array:
    """Both joint-angle solutions that put the end-effector at p, elbow up first.

    With r^2 = |p|^2, cos q2 = (r^2 - l1^2 - l2^2) / (2 l1 l2) (clipped to [-1, 1], so a
    point out of reach gives the nearest stretched or folded arm) and, for each branch
    q2 = -+acos(cos q2), q1 = atan2(p_y, p_x) - atan2(l2 sin q2, l1 + l2 cos q2), wrapped
    to [-pi, pi].

    Args:
        geometry: Link lengths.
        p: End-effector position (2,) [m].

    Returns:
        (q1, q2) of the elbow-up (q2 <= 0) and elbow-down (q2 >= 0) branches (2, 2) [rad].
    """
    l1, l2 = geometry.lengths
    x, y = float(p[0]), float(p[1])
    cos2 = min(1.0, max(-1.0, (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)))
    solutions = []
    for q2 in (-math.acos(cos2), math.acos(cos2)):
        q1 = math.atan2(y, x) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
        solutions.append((math.remainder(q1, 2 * math.pi), q2))
    return np.array(solutions)
