"""The curvature of the potential along the motion, H = dG/dq as system (4) sees it.

G is the gradient of the potential F (1 + S) in the joint angles, with p moving with q
(p' = J w), so H = dG/dp J + dG/dq is the potential's Hessian in the joint angles:
positive definite at a local minimum, indefinite at a saddle. Two uses: the integrator
takes its stiff part implicitly (`sim.integrate.ark`), and the judging of end states
tells a minimum from a saddle (`sim.integrate.outcomes`).
"""

from __future__ import annotations

import numpy as np

from controller import LyapunovController
from sim.common import Array

# Forward-difference step for H [rad]: about sqrt(machine epsilon) of angles of order 1.
_FD_STEP = 1e-7


def curvature(controller: LyapunovController, p: Array, q: Array, J: Array, G0: Array) -> Array:
    """H = dG/dp J + dG/dq (n, 2, 2) by forward differences, symmetrised; NaN where unknown.

    Args:
        controller: The control law.
        p: End-effector positions (n, 2) [m].
        q: Joint angles (n, 2) [rad].
        J: End-effector Jacobians at (p, q) (n, 2, 2) [m/rad].
        G0: G at (p, q) (n, 2) [rad/s^2].

    Returns:
        H (n, 2, 2) [rad/s^2 per rad].
    """
    n = len(q)
    H = np.empty((n, 2, 2))
    zero_w = np.zeros((n, 2))  # G does not depend on w
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for k in range(2):
            dq = np.zeros((n, 2))
            dq[:, k] = _FD_STEP
            G = controller.evaluate(p + J[:, :, k] * _FD_STEP, q + dq, zero_w).G
            H[:, :, k] = (G - G0) / _FD_STEP
    return 0.5 * (H + H.transpose(0, 2, 1))


def eigen(H: Array) -> tuple[Array, Array, Array]:
    """Closed-form eigen-decomposition of symmetric 2 x 2 matrices (n, 2, 2).

    Returns:
        Eigenvalues (n, 2), larger first, and their unit eigenvectors v, u (n, 2).
    """
    a, b, d = H[:, 0, 0], H[:, 0, 1], H[:, 1, 1]
    mean, radius = 0.5 * (a + d), np.hypot(0.5 * (a - d), b)
    theta = 0.5 * np.arctan2(2 * b, a - d)
    v = np.stack((np.cos(theta), np.sin(theta)), axis=1)
    u = np.stack((-v[:, 1], v[:, 0]), axis=1)
    return np.stack((mean + radius, mean - radius), axis=1), v, u
