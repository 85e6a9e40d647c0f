"""The small dense linear algebra of the compiled integrator, one n x n system at a time
(n the arm's joints, 2 to 12): symmetric eigenpairs, a linear solve, and the step of a
pseudo-inverse.

For n = 2 the eigenpairs and the solve are in closed form, as the two-link integrator
always had them; for more joints the eigenpairs come from LAPACK (`np.linalg.eigh`) and
the solve from Gaussian elimination with partial pivoting. Each gives NaN, not an
error, where its input is not finite or singular: the integrator tests for it.
"""

from __future__ import annotations

import math

import numpy as np

from sim.choices import Array
from sim.integrate.jit import inlined, internal


@inlined
def symmetric_eigen(H: Array, lam: Array, vectors: Array) -> None:
    """Eigenvalues of a symmetric H (n, n), largest first, and their unit eigenvectors.

    For n = 2, with H = [[a, b], [b, d]]: lambda = (a + d) / 2 +- hypot((a - d) / 2, b)
    and the first eigenvector (cos theta, sin theta), theta = atan2(2 b, a - d) / 2.

    Args:
        H: The matrix (n, n); only read.
        lam: Out: eigenvalues (n,), largest first; NaN where H is not finite.
        vectors: Out: the eigenvectors as columns (n, n), in the order of lam.
    """
    n = H.shape[0]
    if n == 2:
        a, b, d = H[0, 0], H[0, 1], H[1, 1]
        mean, radius = 0.5 * (a + d), np.hypot(0.5 * (a - d), b)
        theta = 0.5 * np.arctan2(2 * b, a - d)
        cos, sin = np.cos(theta), np.sin(theta)
        lam[0], lam[1] = mean + radius, mean - radius
        vectors[0, 0], vectors[1, 0] = cos, sin
        vectors[0, 1], vectors[1, 1] = -sin, cos
        return
    if not np.all(np.isfinite(H)):  # LAPACK refuses it
        lam[:] = np.nan
        vectors[:, :] = np.nan
        return
    ascending, columns = np.linalg.eigh(H)
    for j in range(n):
        lam[j] = ascending[n - 1 - j]
        vectors[:, j] = columns[:, n - 1 - j]


@inlined
def solve(A: Array, b: Array, x: Array) -> None:
    """x with A x = b (n,): by Cramer's rule for n = 2, by Gaussian elimination with
    partial pivoting otherwise (A and b are overwritten then); inf or NaN where A is
    singular or not finite.

    Args:
        A: The matrix (n, n).
        b: The right-hand side (n,).
        x: Out: the solution (n,).
    """
    n = b.shape[0]
    if n == 2:
        det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
        x[0] = (A[1, 1] * b[0] - A[0, 1] * b[1]) / det
        x[1] = (A[0, 0] * b[1] - A[1, 0] * b[0]) / det
        return
    for col in range(n):
        pivot = col
        for row in range(col + 1, n):
            if abs(A[row, col]) > abs(A[pivot, col]):
                pivot = row
        if not A[pivot, col] != 0.0:  # singular, or NaN in A
            x[:] = np.nan
            return
        if pivot != col:
            for j in range(n):
                A[col, j], A[pivot, j] = A[pivot, j], A[col, j]
            b[col], b[pivot] = b[pivot], b[col]
        for row in range(col + 1, n):
            factor = A[row, col] / A[col, col]
            for j in range(col, n):
                A[row, j] -= factor * A[col, j]
            b[row] -= factor * b[col]
    for row in range(n - 1, -1, -1):
        value = b[row]
        for j in range(row + 1, n):
            value -= A[row, j] * x[j]
        x[row] = value / A[row, row]


@internal
def pseudo_inverse_step(lam: Array, vectors: Array, G: Array, flat: float, dq: Array) -> None:
    """dq = H^+ G from the eigenpairs of a symmetric H: sum_i v_i (v_i . G) / lambda_i
    over the |lambda_i| above `flat` times the largest |lambda| (NumPy's `pinv(H,
    rcond=flat, hermitian=True)`); NaN where lambda or G is not finite.

    Args:
        lam: Eigenvalues (n,).
        vectors: Unit eigenvectors as columns (n, n).
        G: The vector (n,).
        flat: Relative cut-off of the eigenvalues left out.
        dq: Out: the step (n,).
    """
    n = G.shape[0]
    if not (np.all(np.isfinite(lam)) and np.all(np.isfinite(G))):
        dq[:] = np.nan
        return
    largest = 0.0
    for i in range(n):
        largest = max(largest, abs(lam[i]))
    dq[:] = 0.0
    for i in range(n):
        if abs(lam[i]) > flat * largest:
            along = 0.0
            for j in range(n):
                along += vectors[j, i] * G[j]
            for j in range(n):
                dq[j] += vectors[j, i] * along / lam[i]


@internal
def norm(v: Array) -> float:
    """|v|, the Euclidean length of v (n,): hypot for n = 2 (as the two-link judge)."""
    if v.shape[0] == 2:
        return math.hypot(v[0], v[1])
    total = 0.0
    for x in v:
        total += x * x
    return math.sqrt(total)
