"""Planar two-link kinematics, on one state or on a batch (leading axes broadcast).

Angles follow the paper: theta1 of link 1 from the x axis, theta2 of link 2 relative to
link 1, both anticlockwise [rad]. Arrays of joint angles have shape (..., 2).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from controller.params import ArmGeometry

Array = NDArray[np.float64]


def forward_kinematics(geometry: ArmGeometry, q: Array) -> Array:
    """End-effector position, equation (1) of the paper.

    p = (l1 cos q1 + l2 cos(q1 + q2),  l1 sin q1 + l2 sin(q1 + q2))

    Args:
        geometry: Link lengths.
        q: Joint angles (..., 2) [rad].

    Returns:
        End-effector position (..., 2) [m].
    """
    q1 = q[..., 0]
    q12 = q1 + q[..., 1]
    p = np.empty(q.shape)
    p[..., 0] = geometry.l1 * np.cos(q1) + geometry.l2 * np.cos(q12)
    p[..., 1] = geometry.l1 * np.sin(q1) + geometry.l2 * np.sin(q12)
    return p


def elbow_position(geometry: ArmGeometry, q: Array) -> Array:
    """Elbow position e = l1 (cos q1, sin q1) (..., 2) [m]."""
    q1 = q[..., 0]
    return np.stack((geometry.l1 * np.cos(q1), geometry.l1 * np.sin(q1)), axis=-1)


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
    J[..., 0, 1] = -geometry.l2 * np.sin(q12)
    J[..., 1, 0] = p[..., 0]
    J[..., 1, 1] = geometry.l2 * np.cos(q12)
    return J
