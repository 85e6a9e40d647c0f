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
    """H = dG/dp J + dG/dq (r, n, n) by forward differences, symmetrised; NaN where unknown.

    Args:
        controller: The control law.
        p: End-effector positions (r, 2) [m].
        q: Joint angles (r, n) [rad].
        J: End-effector Jacobians at (p, q) (r, 2, n) [m/rad].
        G0: G at (p, q) (r, n) [rad/s^2].

    Returns:
        H (r, n, n) [rad/s^2 per rad].
    """
    r, n = q.shape
    H = np.empty((r, n, n))
    zero_w = np.zeros((r, n))  # G does not depend on w
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for k in range(n):
            dq = np.zeros((r, n))
            dq[:, k] = _FD_STEP
            G = controller.evaluate(p + J[:, :, k] * _FD_STEP, q + dq, zero_w).G
            H[:, :, k] = (G - G0) / _FD_STEP
    return 0.5 * (H + H.transpose(0, 2, 1))


def eigen(H: Array) -> tuple[Array, Array]:
    """Eigen-decomposition of symmetric n x n matrices H (r, n, n): in closed form for
    n = 2 (the numbers the two-link integrator always had), by LAPACK otherwise; NaN
    where H is not finite.

    Returns:
        Eigenvalues (r, n), largest first, and their unit eigenvectors as the columns of
        (r, n, n), in the same order.
    """
    r, n = H.shape[:2]
    if n == 2:
        a, b, d = H[:, 0, 0], H[:, 0, 1], H[:, 1, 1]
        mean, radius = 0.5 * (a + d), np.hypot(0.5 * (a - d), b)
        theta = 0.5 * np.arctan2(2 * b, a - d)
        v = np.stack((np.cos(theta), np.sin(theta)), axis=1)
        u = np.stack((-v[:, 1], v[:, 0]), axis=1)
        return np.stack((mean + radius, mean - radius), axis=1), np.stack((v, u), axis=2)
    lam, vectors = np.full((r, n), np.nan), np.full((r, n, n), np.nan)
    finite = np.all(np.isfinite(H), axis=(1, 2))
    if finite.any():
        ascending, columns = np.linalg.eigh(H[finite])
        lam[finite], vectors[finite] = ascending[:, ::-1], columns[:, :, ::-1]
    return lam, vectors


def solve_rows(A: Array, b: Array) -> Array:
    """x with A x = b for each of r systems, A (r, n, n), b (r, n): by Cramer's rule for
    n = 2 (the two-link integrator's numbers), by LU otherwise; inf or NaN where A is
    singular or not finite, as Cramer's rule gives, without a warning only inside the
    caller's `np.errstate`."""
    n = A.shape[1]
    if n == 2:
        det = A[:, 0, 0] * A[:, 1, 1] - A[:, 0, 1] * A[:, 1, 0]
        x0 = (A[:, 1, 1] * b[:, 0] - A[:, 0, 1] * b[:, 1]) / det
        x1 = (A[:, 0, 0] * b[:, 1] - A[:, 1, 0] * b[:, 0]) / det
        return np.stack((x0, x1), axis=1)
    x = np.full(b.shape, np.nan)
    det = np.linalg.det(np.where(np.isfinite(A), A, 0.0))
    regular = np.all(np.isfinite(A), axis=(1, 2)) & (det != 0.0)
    if regular.any():
        x[regular] = np.linalg.solve(A[regular], b[regular][:, :, None])[:, :, 0]
    return x
