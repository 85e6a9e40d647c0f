"""The CBF law compiled: its rows, its QP and its rule for an infeasible QP, at one state.

The maths is `controller.laws.cbf`'s: the nominal control u_nom = -K_d w - K_p J^T (p - p*),
each barrier's h_i, a_i = dh_i/dq, h_t,i and c_i, and the rows G u >= g of the QP

    a_i . u >= -(c_i + k1 (a_i . w + h_t,i) + k0 (h_i - H_FLOOR))   (barriers, in order)
    -M_j . u >= b_j - (tau_max_j - TORQUE_INSIDE)                   (tau_j <= the limit)
     M_j . u >= -(tau_max_j - TORQUE_INSIDE) - b_j                  (tau_j >= -the limit)

the torque rows only when the caller gives limits. `cbf_one` solves the QP
(`controller.laws.qp.qp_one`); infeasible with the torque rows, it solves it again without
them (RELAXED: the motors clip what they cannot give); infeasible without them, u = u_nom
(FALLBACK). Which rows contradict is for the caller to find, in Python
(`controller.laws.qp.contradicting_rows`): it runs only at such a step.

The affine barriers' terms are here (`affine_barriers_one`), the obstacles' their
kinds' (`controller.obstacles.rows.obstacle_barriers_one`); `barrier_terms_one` puts
both in the law's order, as `controller.laws.cbf_table.cbf_table` made it. For an
affine W_i = A_i . phi(p, q) + c, with phi_j = q_1 + ... + q_j and its rate s_j = w_1 +
... + w_j,

    d^2 p[w, w]           = -sum_j l_j (cos phi_j, sin phi_j) s_j^2
    d^2 (cos phi_j)[w, w] = -cos phi_j s_j^2,   d^2 (sin phi_j)[w, w] = -sin phi_j s_j^2,

and the q_j and |q_j| features have none (|q_j| is smooth where W > 0 needs it): so
c_i = A_i . d^2 phi[w, w]. For two links, s_1 = w1 and s_2 = w1 + w2. Everything takes
the arm's n joints from q (n,).
"""

from __future__ import annotations

import numba
import numpy as np

from controller.compiled import affine_one, angles_one, jacobian_one
from controller.laws.cbf_table import CbfTable
from controller.laws.qp import INFEASIBLE, OPTIMAL, qp_one
from controller.obstacles.rows import obstacle_barriers_one
from controller.types import Array

# The rows keep h_i >= H_FLOOR rather than >= 0: the filter rides a barrier it may reach,
# and at h = 0 the solver's and the integrator's tolerances would put it a hair below,
# which the loops stop as a crossing.
H_FLOOR = 1e-6  # [m, rad or m^2: h's unit]
# The torque rows aim this far within the limit, so that the solver's tolerance never
# makes the motors clip its answer: far above `controller.laws.qp.PRIMAL_TOL` (1e-10, of the
# normalised slack) and a hundred times DAQP's 1e-6.
TORQUE_INSIDE = 1e-4  # [N m]
# `cbf_one`'s answers: solved with every row; solved without the torque rows; no u meets
# the barrier rows (u = u_nom); the solver stalled (no answer: the caller raises).
SOLVED, RELAXED, FALLBACK, FAILED = 0, 1, 2, 3


@numba.njit(cache=True, error_model="numpy")
def affine_barriers_one(
    A: Array,
    offset: Array,
    p: Array,
    q: Array,
    w: Array,
    trig: Array,
    J: Array,
    lengths: Array,
    h: Array,
    a: Array,
    c: Array,
) -> None:
    """h, a = J^T dh/dp + dh/dq and c of the affine barriers at one state (h_t = 0):
    c_i = A_i[p] . d^2p[w, w] - sum_{j<n} (A_i[cos phi_j] cos phi_j + A_i[sin phi_j]
    sin phi_j) s_j^2, with d^2p[w, w] = -sum_j l_j (cos phi_j, sin phi_j) s_j^2.

    Args:
        A, offset: The barriers (ka, 4n), (ka,).
        p: End-effector position (2,) [m].
        q, w: Joint angles [rad] and rates [rad/s] (n,).
        trig: `angles_one` of q (n, 2).
        J: J(p, q) (2, n) (`jacobian_one`).
        lengths: Link lengths (n,) [m].
        h, a, c: Out: (ka,), (ka, n), (ka,) [m or rad, per rad, per s^2].
    """
    ka, n = A.shape[0], q.shape[0]
    gp = np.empty((ka, 2))
    affine_one(A, offset, p, q, trig, h, gp, a)  # a = dh/dq, for now
    for i in range(ka):
        for m in range(n):
            a[i, m] = gp[i, 0] * J[0, m] + gp[i, 1] * J[1, m] + a[i, m]
        c[i] = 0.0
    first = 2 + 2 * n  # the column of cos phi_1
    ppx = ppy = s = 0.0
    for j in range(n):
        s += w[j]
        ppx -= lengths[j] * trig[j, 0] * s * s
        ppy -= lengths[j] * trig[j, 1] * s * s
        if j < n - 1:  # the cos and sin features stop at link n - 1
            for i in range(ka):
                bend = A[i, first + 2 * j] * trig[j, 0] + A[i, first + 2 * j + 1] * trig[j, 1]
                c[i] -= bend * s * s
    for i in range(ka):
        c[i] += A[i, 0] * ppx + A[i, 1] * ppy


@numba.njit(cache=True, error_model="numpy")
def barrier_terms_one(
    table: CbfTable,
    p: Array,
    q: Array,
    w: Array,
    t: float,
    trig: Array,
    J: Array,
    h: Array,
    a: Array,
    ht: Array,
    c: Array,
) -> None:
    """h, a, h_t and c of every barrier of the law at one state and time t [s], in its
    order; trig and J (Out: (n, 2), (2, n)) are q's `angles_one` and J(p, q)."""
    A, Ob = table.A, table.Ob
    n, ka = q.shape[0], A.shape[0]
    k = ka + Ob.shape[0]
    lengths = table.gains[2 + 2 * n : 2 + 3 * n]
    angles_one(q, trig)
    jacobian_one(p, lengths, trig, J)
    H, G, Ht, C = np.empty(k), np.empty((k, n)), np.zeros(k), np.empty(k)
    affine_barriers_one(A, table.offset, p, q, w, trig, J, lengths, H[:ka], G[:ka], C[:ka])
    if Ob.shape[0]:
        obstacle_barriers_one(Ob, table.kinds, lengths, q, w, t, H[ka:], G[ka:], Ht[ka:], C[ka:])
    for i in range(k):
        j = int(table.order[i])  # int64, or float64 in a kernel's data
        h[i], ht[i], c[i] = H[j], Ht[j], C[j]
        for m in range(n):
            a[i, m] = G[j, m]


@numba.njit(cache=True, error_model="numpy")
def cbf_watch_one(
    table: CbfTable,
    p: Array,
    q: Array,
    w: Array,
    t: float,
    trig: Array,
    J: Array,
    h: Array,
    a: Array,
    ht: Array,
    c: Array,
) -> float:
    """What a loop watches at one state and time t [s]: every barrier's h_i into h (k,)
    (`barrier_terms_one`, whose other outputs are work space here) and the nominal
    attractor's energy V = 1/2 |p - p*|^2 + 1/2 |w|^2, returned."""
    barrier_terms_one(table, p, q, w, t, trig, J, h, a, ht, c)
    e0, e1 = p[0] - table.gains[0], p[1] - table.gains[1]
    rates = w[0] * w[0]
    for m in range(1, w.shape[0]):  # in order from the first, as NumPy sums a few terms
        rates += w[m] * w[m]
    return 0.5 * (e0 * e0 + e1 * e1) + 0.5 * rates


@numba.njit(cache=True, error_model="numpy")
def cbf_rows_one(
    table: CbfTable,
    p: Array,
    q: Array,
    w: Array,
    t: float,
    M: Array,
    b: Array,
    limit: Array,
    h: Array,
    G: Array,
    g: Array,
    u_nom: Array,
) -> None:
    """The QP of the law (module docstring) at one state and time t [s].

    Args:
        table: The law.
        p: End-effector position (2,) [m].
        q, w: Joint angles [rad] and rates [rad/s] (n,).
        t: Time [s].
        M, b: Joint-space inertia (n, n) [N m per rad/s^2] and bias torques (n,) [N m],
            read only with limits.
        limit: The motors' limits (n,) [N m], or () for no torque rows.
        h: Out: barrier values (k,).
        G, g: Out: the rows (k + 2 len(limit), n) and (k + 2 len(limit),), barriers first;
            longer arrays keep what follows.
        u_nom: Out: the nominal control (n,) [rad/s^2].
    """
    n, k = q.shape[0], table.order.shape[0]
    trig, J, ht, c = np.empty((n, 2)), np.empty((2, n)), np.empty(k), np.empty(k)
    barrier_terms_one(table, p, q, w, t, trig, J, h, G[:k], ht, c)
    rows_from_terms_one(table, p, w, J, h, ht, c, M, b, limit, G, g, u_nom)


@numba.njit(cache=True, error_model="numpy")
def rows_from_terms_one(
    table: CbfTable,
    p: Array,
    w: Array,
    J: Array,
    h: Array,
    ht: Array,
    c: Array,
    M: Array,
    b: Array,
    limit: Array,
    G: Array,
    g: Array,
    u_nom: Array,
) -> None:
    """The QP's rows and u_nom from the barriers' terms at one state (`barrier_terms_one`:
    J, h, ht and c, and a = dh/dq already in G[:k]); M, b and limit as `cbf_rows_one`."""
    gains = table.gains
    n, k = w.shape[0], table.order.shape[0]
    k0, k1 = gains[2 + 3 * n], gains[3 + 3 * n]
    e0, e1 = p[0] - gains[0], p[1] - gains[1]
    for m in range(n):
        u_nom[m] = -gains[2 + n + m] * w[m] - gains[2 + m] * (J[0, m] * e0 + J[1, m] * e1)
    for i in range(k):
        rate = 0.0
        for m in range(n):
            rate += G[i, m] * w[m]
        g[i] = -(c[i] + k1 * (rate + ht[i]) + k0 * (h[i] - H_FLOOR))
    for j in range(limit.shape[0]):
        inside = limit[j] - TORQUE_INSIDE
        for m in range(n):
            G[k + j, m] = -M[j, m]
            G[k + n + j, m] = M[j, m]
        g[k + j] = b[j] - inside
        g[k + n + j] = -inside - b[j]


@numba.njit(cache=True, error_model="numpy")
def cbf_one(
    table: CbfTable,
    p: Array,
    q: Array,
    w: Array,
    t: float,
    M: Array,
    b: Array,
    limit: Array,
    h: Array,
    G: Array,
    g: Array,
    u_nom: Array,
    u: Array,
    lam: Array,
) -> int:
    """The law's u at one state: `cbf_rows_one`'s QP solved under the rule of the module
    docstring.

    Args:
        table .. u_nom: As `cbf_rows_one`.
        u: Out: joint accelerations (n,) [rad/s^2].
        lam: Out: the multipliers of the rows solved (k + 2 len(limit),), >= 0; those of
            the torque rows 0 when RELAXED, all 0 when FALLBACK.

    Returns:
        SOLVED, RELAXED, FALLBACK or FAILED.
    """
    cbf_rows_one(table, p, q, w, t, M, b, limit, h, G, g, u_nom)
    return solve_rows_one(table.order.shape[0], limit.shape[0], G, g, u_nom, u, lam)


@numba.njit(cache=True, error_model="numpy")
def solve_rows_one(
    k: int, limited: int, G: Array, g: Array, u_nom: Array, u: Array, lam: Array
) -> int:
    """The QP of k barrier rows and, when `limited` (the motors' count) is not 0, the
    torque rows after them, solved under the rule of the module docstring; u, lam and the
    answer as `cbf_one`."""
    m = k + 2 * limited
    if m > k:
        status = qp_one(u_nom, G[:m], g[:m], u, lam[:m])
        if status == OPTIMAL:
            return SOLVED
        if status != INFEASIBLE:
            return FAILED
        for i in range(k, m):
            lam[i] = 0.0
    status = qp_one(u_nom, G[:k], g[:k], u, lam[:k])
    if status == OPTIMAL:
        return RELAXED if m > k else SOLVED
    return FALLBACK if status == INFEASIBLE else FAILED
