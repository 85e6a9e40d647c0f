"""The CBF law's QP, min |u - u_nom|^2 subject to G u >= g, solved in compiled code.

The minimiser is the projection of u_nom [rad/s^2] onto the polyhedron G u >= g in R^n
(n joints; at the minimiser at most n rows are active). With the rows normalised, n_i = G_i /
|G_i| and b_i = g_i / |G_i| (a row G_i = 0 holds for every u if g_i <= 0, for none
otherwise), the KKT conditions of the equivalent min 1/2 |u - u_nom|^2 are

    u = u_nom + sum_i mu_i n_i,   mu_i >= 0,   n_i . u >= b_i,   mu_i (n_i . u - b_i) = 0,

and the multipliers of |u - u_nom|^2 on the rows as given (2 (u - u_nom) = G^T lambda)
are lambda_i = 2 mu_i / |G_i|.

`qp_one` is Goldfarb and Idnani's dual active-set method (1983) for this Hessian: from
u = u_nom and no active row (the dual's feasible start), while a row is violated by more
than PRIMAL_TOL it takes the most violated one, p with slack s_p = n_p . u - b_p < 0, and
moves along

    z = (I - Q1 Q1^T) n_p           (the primal direction; Q1 R = N, the active normals)
    r = R^-1 Q1^T n_p               (the active multipliers' rates: n_p = N r + z)

u += t z, mu_A -= t r, mu_p += t, by t = min(-s_p / |z|^2, min over r_j > 0 of
mu_j / r_j): the first makes p active, the second drops the active row whose multiplier
reaches 0, and the step goes on with p. Where z = 0 and no r_j > 0, no u meets p and the
active rows together: the QP is infeasible (its dual unbounded), which is how DAQP, the
dual active-set solver the law used before, tells it too. Each step raises the dual
objective, so no active set comes back and the method ends; the active normals stay
linearly independent (p is added only with z != 0), so at most n are active, and Q1, R
come from Gram-Schmidt, twice over (orthogonal to rounding), of at most n columns:
O(n^3) per change of the active set. At the end u and mu are solved anew from the active
rows, y = R^-T (b_A - N^T u_nom), u = u_nom + Q1 y, mu_A = R^-1 y: the minimiser of the
final active set, as DAQP computes its own.

Tolerances: a row counts as violated below -PRIMAL_TOL (1 + |b_i|) of normalised slack
[rad/s^2] (DAQP stops at 1e-6); n_p is in the span of the active normals where |z| <=
DEPENDENT (n_p a unit vector); r_j > DUAL_TOL moves mu_j. `solve_qp` calls it from Python;
DAQP on the same problem (`benchmarks.qp_solvers.solve_daqp`) is the reference the
benchmark and the tests check it against.
"""

from __future__ import annotations

import itertools
import math

import numba
import numpy as np
from numpy.typing import NDArray

from controller.types import Array

# `qp_one`'s answers: the minimiser; no u meets every row; no answer in MAX_CHANGES
# changes of the active set (rounding that cycles: not a property of the QP).
OPTIMAL, INFEASIBLE, STALLED = 1, -1, -2
PRIMAL_TOL = 1e-10  # [rad/s^2 per unit of 1 + |b_i|]: far above the slacks' rounding
DEPENDENT = 1e-10  # |z| of a unit normal in the active rows' span, to rounding
DUAL_TOL = 1e-12  # a multiplier's rate r_j that is 0 but for rounding
MAX_CHANGES = 1000  # changes of the active set, far beyond what m rows take


class QpError(RuntimeError):
    """The solver stopped without an answer for a reason other than infeasibility."""


@numba.njit(cache=True, error_model="numpy")
def _factor(G: Array, scale: Array, active: NDArray[np.int64], k: int, Q: Array, R: Array) -> None:
    """Q[:, :k] R[:k, :k] = N, the unit normals of the active rows as columns (Gram-Schmidt,
    each column projected twice)."""
    n = G.shape[1]
    for c in range(k):
        row = active[c]
        for i in range(n):
            Q[i, c] = G[row, i] / scale[row]
        for j in range(c):
            R[j, c] = 0.0
        for _ in range(2):
            for j in range(c):
                d = 0.0
                for i in range(n):
                    d += Q[i, j] * Q[i, c]
                R[j, c] += d
                for i in range(n):
                    Q[i, c] -= d * Q[i, j]
        norm = 0.0
        for i in range(n):
            norm += Q[i, c] * Q[i, c]
        R[c, c] = math.sqrt(norm)
        for i in range(n):
            Q[i, c] /= R[c, c]


@numba.njit(cache=True, error_model="numpy")
def _direction(
    G: Array, scale: Array, p: int, Q: Array, R: Array, k: int, z: Array, r: Array
) -> float:
    """z = (I - Q1 Q1^T) n_p and r = R^-1 Q1^T n_p (module docstring); returns |z|."""
    n = G.shape[1]
    for i in range(n):
        z[i] = G[p, i] / scale[p]
    for j in range(k):
        r[j] = 0.0
    for _ in range(2):
        for j in range(k):
            d = 0.0
            for i in range(n):
                d += Q[i, j] * z[i]
            r[j] += d
            for i in range(n):
                z[i] -= d * Q[i, j]
    for j in range(k - 1, -1, -1):
        for c in range(j + 1, k):
            r[j] -= R[j, c] * r[c]
        r[j] /= R[j, j]
    norm = 0.0
    for i in range(n):
        norm += z[i] * z[i]
    return math.sqrt(norm)


@numba.njit(cache=True, error_model="numpy")
def _slack(G: Array, g: Array, scale: Array, i: int, u: Array) -> float:
    """n_i . u - b_i [rad/s^2]."""
    s = -g[i]
    for j in range(G.shape[1]):
        s += G[i, j] * u[j]
    return s / scale[i]


@numba.njit(cache=True, error_model="numpy")
def _most_violated(
    G: Array, g: Array, scale: Array, is_active: NDArray[np.bool_], u: Array
) -> int:
    """The inactive row of the most negative slack beyond PRIMAL_TOL, or -1 if none."""
    worst, p = 0.0, -1
    for i in range(G.shape[0]):
        if is_active[i] or scale[i] == 0.0:
            continue
        s = _slack(G, g, scale, i, u)
        if s < -PRIMAL_TOL * (1.0 + abs(g[i]) / scale[i]) and s < worst:
            worst, p = s, i
    return p


@numba.njit(cache=True, error_model="numpy")
def _start(u_nom: Array, u: Array, lam: Array) -> None:
    """u = u_nom and lam = 0, element by element (a slice assignment takes numba seconds
    to compile)."""
    for i in range(u.shape[0]):
        u[i] = u_nom[i]
    for i in range(lam.shape[0]):
        lam[i] = 0.0


@numba.njit(cache=True, error_model="numpy")
def qp_one(u_nom: Array, G: Array, g: Array, u: Array, lam: Array) -> int:
    """argmin |u - u_nom|^2 s.t. G u >= g and its multipliers (module docstring).

    Args:
        u_nom: The unconstrained minimiser (n,) [rad/s^2].
        G: Rows (m, n).
        g: Right-hand sides (m,).
        u: Out: the minimiser (n,) [rad/s^2]; u_nom where no row is violated, and where
            the QP is infeasible.
        lam: Out: multipliers (m,) >= 0, 2 (u - u_nom) = G^T lam; zero but on active rows.

    Returns:
        OPTIMAL, INFEASIBLE or STALLED.
    """
    m, n = G.shape
    _start(u_nom, u, lam)
    scale = np.empty(m)
    for i in range(m):
        norm = 0.0
        for j in range(n):
            norm += G[i, j] * G[i, j]
        scale[i] = math.sqrt(norm)
        if scale[i] == 0.0 and g[i] > PRIMAL_TOL * (1.0 + abs(g[i])):
            return INFEASIBLE  # 0 >= g_i > 0
    mu, is_active = np.zeros(m), np.zeros(m, np.bool_)
    active = np.empty(n, np.int64)
    Q, R, z, r = np.empty((n, n)), np.empty((n, n)), np.empty(n), np.empty(n)
    k, p, changes = 0, -1, 0
    while True:
        if p < 0:
            p = _most_violated(G, g, scale, is_active, u)
            if p < 0:
                break
        changes += 1
        if changes > MAX_CHANGES:
            _start(u_nom, u, lam)
            return STALLED
        length = _direction(G, scale, p, Q, R, k, z, r)
        full = np.inf  # n_p in the active rows' span (all n of them, at most): z = 0
        if length > DEPENDENT and k < n:
            full = -_slack(G, g, scale, p, u) / (length * length)
        partial, block = np.inf, -1
        for j in range(k):
            if r[j] > DUAL_TOL and mu[active[j]] / r[j] < partial:
                partial, block = mu[active[j]] / r[j], j
        if block < 0 and full == np.inf:
            _start(u_nom, u, lam)
            return INFEASIBLE
        step = min(full, partial)
        if full < np.inf:
            for i in range(n):
                u[i] += step * z[i]
        for j in range(k):
            mu[active[j]] -= step * r[j]
        mu[p] += step
        if full <= partial:  # p is met: it joins the active rows
            active[k], is_active[p] = p, True
            k += 1
            p = -1
        else:  # an active row's multiplier reached 0: it leaves, p is still to meet
            is_active[active[block]], mu[active[block]] = False, 0.0
            for j in range(block, k - 1):
                active[j] = active[j + 1]
            k -= 1
        _factor(G, scale, active, k, Q, R)
    # The minimiser of the final active set, solved anew (module docstring).
    for c in range(k):
        row = active[c]
        y = g[row] / scale[row]
        for i in range(n):
            y -= G[row, i] / scale[row] * u_nom[i]
        for j in range(c):
            y -= R[j, c] * r[j]
        r[c] = y / R[c, c]
    _start(u_nom, u, lam)
    for c in range(k):
        for i in range(n):
            u[i] += Q[i, c] * r[c]
    for j in range(k - 1, -1, -1):
        for c in range(j + 1, k):
            r[j] -= R[j, c] * r[c]
        r[j] /= R[j, j]
        lam[active[j]] = max(2.0 * r[j] / scale[active[j]], 0.0)
    return OPTIMAL


def solve_qp(u_nom: Array, G: Array, g: Array) -> tuple[Array, Array] | None:
    """`qp_one` from Python: argmin |u - u_nom|^2 s.t. G u >= g (u_nom (n,), G (m, n),
    g (m,)) and its multipliers (m,); None if infeasible.

    Raises:
        QpError: It stalled (rounding that cycles), which no QP of the law has done.
    """
    n, m = len(u_nom), len(g)
    u, lam = np.empty(n), np.empty(m)
    status = qp_one(
        np.ascontiguousarray(u_nom, np.float64),
        np.ascontiguousarray(G, np.float64),
        np.ascontiguousarray(g, np.float64),
        u,
        lam,
    )
    if status == INFEASIBLE:
        return None
    if status != OPTIMAL:
        raise QpError(f"the QP solver stalled on a QP of {m} rows")
    return u, lam


def contradicting_rows(u_nom: Array, G: Array, g: Array) -> tuple[int, ...]:
    """A set of rows of G u >= g with no common u, for a QP `solve_qp` finds infeasible.

    The rows are half-spaces of u in R^n, so by Helly's theorem some n + 1 of them (or
    fewer) already contradict: the search tries every set of one, two, then three rows
    (a few hundred small QPs, run only at such a step), which for two joints finds a
    smallest set. For more joints, where no set of three contradicts, the deletion filter
    drops each row in turn that the rest still contradict without: an irreducible set (at
    most n + 1 rows), not always a smallest one; every row if rounding hides one.
    """
    for size in (1, 2, 3):
        for subset in itertools.combinations(range(len(g)), size):
            index = list(subset)
            if solve_qp(u_nom, G[index], g[index]) is None:
                return subset
    kept = list(range(len(g)))
    if solve_qp(u_nom, G, g) is None:
        for i in range(len(g)):
            rest = [j for j in kept if j != i]
            if solve_qp(u_nom, G[rest], g[rest]) is None:
                kept = rest
    return tuple(kept)
