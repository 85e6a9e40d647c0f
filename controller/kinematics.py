"""Planar n-link kinematics, on one state or on a batch (leading axes broadcast).

Angles follow the paper: theta1 of link 1 from the x axis, theta_k of link k relative to
link k - 1, all anticlockwise [rad]; phi_k = theta_1 + ... + theta_k is link k's angle
from the x axis. Arrays of joint angles have shape (..., n), 2 <= n <= 12. The compiled
functions of `controller.compiled` do the arithmetic, so that these give the numbers the
compiled law and the physics loop compute.
"""

from __future__ import annotations

import math

import numpy as np

from controller.compiled import ends_rows, jacobian_rows
from controller.params import ArmGeometry, ParameterError
from controller.types import Array


def rows(a: Array, shape: tuple[int, ...], width: int) -> Array:
    """`a` (..., width) broadcast to `shape` and flattened to contiguous rows (r, width),
    the layout the compiled functions take.

    Raises:
        ParameterError: `a` has not `width` components (joint angles of another arm).
    """
    if np.shape(a)[-1:] != (width,):
        raise ParameterError(f"expected {width} values per state, got shape {np.shape(a)}")
    if np.shape(a) != (*shape, width):
        a = np.broadcast_to(a, (*shape, width))
    return np.ascontiguousarray(a, dtype=np.float64).reshape(-1, width)


def link_ends(geometry: ArmGeometry, q: Array) -> Array:
    """The far end of every link, sum_{j<=k} l_j (cos phi_j, sin phi_j) (..., n, 2) [m].

    Row k - 1 is the far end of link k: the elbow for k = 1, the end-effector FK(q) for
    k = n.

    Args:
        geometry: Link lengths.
        q: Joint angles (..., n) [rad].

    Returns:
        The links' far ends (..., n, 2) [m].
    """
    Q = rows(q, np.shape(q)[:-1], geometry.joints)
    ends = np.empty((*Q.shape, 2))
    ends_rows(np.array(geometry.lengths), Q, ends)
    return ends.reshape(*np.shape(q), 2)


def forward_kinematics(geometry: ArmGeometry, q: Array) -> Array:
    """End-effector position, equation (1) of the paper for n = 2.

    p = sum_j l_j (cos phi_j, sin phi_j)

    Args:
        geometry: Link lengths.
        q: Joint angles (..., n) [rad].

    Returns:
        End-effector position (..., 2) [m].
    """
    return link_ends(geometry, q)[..., -1, :]


def end_effector_jacobian(geometry: ArmGeometry, p: Array, q: Array) -> Array:
    """dp/dq in the form of the paper's equation (2), J(p, q) (..., 2, n).

        J[:, 0] = (-p_y, p_x)
        J[:, k] = sum_{j>=k} l_j (-sin phi_j, cos phi_j)      (k >= 2, from 1)

    For n = 2: [[-p_y, -l2 sin(q1 + q2)], [p_x, l2 cos(q1 + q2)]]. It equals the
    Jacobian of `forward_kinematics` when p = FK(q). System (4) carries p as a state of
    its own and moves it with this J, so the controller uses it too: then
    dV/dt = -sum_k alpha_k w_k^2 holds exactly even when p starts off FK(q), as Table
    V's rounded initial state does.

    Args:
        geometry: Link lengths.
        p: End-effector position (..., 2) [m].
        q: Joint angles (..., n) [rad].

    Returns:
        J with J[..., i, k] = dp_i / dq_k [m/rad].
    """
    shape = np.broadcast_shapes(np.shape(p)[:-1], np.shape(q)[:-1])
    n = geometry.joints
    P, Q = rows(p, shape, 2), rows(q, shape, n)
    J = np.empty((len(Q), 2, n))
    jacobian_rows(np.array(geometry.lengths), P, Q, J)
    return J.reshape(*shape, 2, n)


def inverse_kinematics(geometry: ArmGeometry, p: Array) -> Array:
    """Both joint-angle solutions of a two-link arm that put the end-effector at p,
    elbow up first.

    With r^2 = |p|^2, cos q2 = (r^2 - l1^2 - l2^2) / (2 l1 l2) (clipped to [-1, 1], so a
    point out of reach gives the nearest stretched or folded arm) and, for each branch
    q2 = -+acos(cos q2), q1 = atan2(p_y, p_x) - atan2(l2 sin q2, l1 + l2 cos q2), wrapped
    to [-pi, pi]. A redundant arm (n > 2) has a continuum of solutions: refused.

    Args:
        geometry: Link lengths of two links.
        p: End-effector position (2,) [m].

    Returns:
        (q1, q2) of the elbow-up (q2 <= 0) and elbow-down (q2 >= 0) branches (2, 2) [rad].

    Raises:
        ParameterError: The arm has more than two links.
    """
    if geometry.joints != 2:
        raise ParameterError(
            f"inverse kinematics in closed form is for two links, got {geometry.joints}"
        )
    l1, l2 = geometry.lengths
    x, y = float(p[0]), float(p[1])
    cos2 = min(1.0, max(-1.0, (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)))
    solutions = []
    for q2 in (-math.acos(cos2), math.acos(cos2)):
        q1 = math.atan2(y, x) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
        solutions.append((math.remainder(q1, 2 * math.pi), q2))
    return np.array(solutions)
