"""The control law compiled: one definition of u(p, q, w), for one state or a batch.

numba compiles these functions (cached on disk beside this file; NumPy's error model,
so that 1 / 0 is inf as in NumPy and a state outside D(V) gives inf or nan, not an
error). `LyapunovController` calls them on batches, the kinematic right-hand side and
the batched integrator through it, and the physics loop (`sim.physics.compiled`) calls
`law` inside its own compiled loop, one state per physics step. Every function takes
the joint angles as an array q (n,) and loops over the n joints: one implementation for
every arm of 2 to 12 links. The maths, with phi_j = q_1 + ... + q_j the absolute angle
of link j, u_j = (cos phi_j, sin phi_j), e = p - p*, F = 1/2 |e|^2 and
S = sum_i beta_i / W_i:

    FK(q)   = sum_j l_j u_j                     (the far end of link k: the sum to k)
    J(p, q) = [(-p_y, p_x), sum_{j>=2} l_j u_j', ..., l_n u_n'],  u_j' = (-sin, cos) phi_j
    dV/dp   = e (1 + S) - F sum_i beta_i / W_i^2 dW_i/dp
    dV/dq   =           - F sum_i beta_i / W_i^2 dW_i/dq
    G       = J(p, q)^T dV/dp + dV/dq
    u       = -alpha * w - G
    V       = F (1 + S) + 1/2 |w|^2

J's first column is the paper's (-p_y, p_x) of the carried end-effector state p
(equation (2)), so that dV/dt = -sum_k alpha_k w_k^2 holds exactly even when p starts
off FK(q); column k >= 2 is d FK / d q_k. The affine avoidance functions are
W = a . phi(p, q) + c over the features

    phi = (p_x, p_y, q_1..q_n, |q_1|..|q_n|, cos phi_1, sin phi_1, .., cos phi_{n-1},
           sin phi_{n-1})                                     (4 n features)

(`controller.avoidance`): for n = 2 the paper's eight, (p_x, p_y, q1, q2, |q1|, |q2|,
cos q1, sin q1). The far end of link k < n is sum_{j<=k} l_j u_j, linear in them with
the lengths in the coefficients.

Sums run in the order the two-link code wrote them, so that a two-link arm gives the
same numbers to the last bit as before the law took n joints.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from controller.types import Array


def feature_count(n: int) -> int:
    """Number of affine features of an arm of n joints, 4 n (module docstring)."""
    return 4 * n


@numba.njit(cache=True, error_model="numpy")
def angles_one(q: Array, trig: Array) -> None:
    """trig[j] = (cos phi_{j+1}, sin phi_{j+1}), phi_j = q_1 + ... + q_j (n, 2).

    Args:
        q: Joint angles (n,) [rad].
        trig: Out: cosines and sines of the links' absolute angles (n, 2).
    """
    phi = 0.0
    for j in range(q.shape[0]):
        phi = q[j] if j == 0 else phi + q[j]
        trig[j, 0] = math.cos(phi)
        trig[j, 1] = math.sin(phi)


@numba.njit(cache=True, error_model="numpy")
def ends_one(lengths: Array, trig: Array, ends: Array) -> None:
    """The far end of every link, ends[k] = sum_{j<=k} l_j u_j (n, 2) [m]; ends[n-1] is
    FK(q), equation (1) of the paper for n = 2.

    Args:
        lengths: Link lengths (n,) [m].
        trig: `angles_one` of the joint angles (n, 2).
        ends: Out: the links' far ends (n, 2) [m].
    """
    x = y = 0.0
    for j in range(lengths.shape[0]):
        x += lengths[j] * trig[j, 0]
        y += lengths[j] * trig[j, 1]
        ends[j, 0] = x
        ends[j, 1] = y


@numba.njit(cache=True, error_model="numpy")
def jacobian_one(p: Array, lengths: Array, trig: Array, J: Array) -> None:
    """J(p, q) of the module docstring (2, n) [m/rad]: (-p_y, p_x), then
    sum_{j>=k} l_j (-sin phi_j, cos phi_j), summed from the last link inwards.

    Args:
        p: End-effector position, the carried state (2,) [m].
        lengths: Link lengths (n,) [m].
        trig: `angles_one` of the joint angles (n, 2).
        J: Out: J[i, k] = dp_i / dq_k (2, n).
    """
    jx = jy = 0.0
    for k in range(lengths.shape[0] - 1, 0, -1):
        jx -= lengths[k] * trig[k, 1]
        jy += lengths[k] * trig[k, 0]
        J[0, k] = jx
        J[1, k] = jy
    J[0, 0] = -p[1]
    J[1, 0] = p[0]


@numba.njit(cache=True, error_model="numpy")
def affine_one(
    A: Array, c: Array, p: Array, q: Array, trig: Array, W: Array, gp: Array, gq: Array
) -> None:
    """W, dW/dp and dW/dq of the affine functions (A (k, 4n), c (k,)) at one state.

    dW/dp = (a_px, a_py); dW/dq_m = a_qm + a_|qm| sign q_m + sum_{j>=m}
    (-a_cos_j sin phi_j + a_sin_j cos phi_j), since phi_j moves with q_m for m <= j.

    Args:
        A: Coefficients, one row per function, in the order of the features (k, 4n).
        c: Offsets (k,).
        p: End-effector position (2,) [m].
        q: Joint angles (n,) [rad].
        trig: `angles_one` of q (n, 2).
        W: Out: values (k,).
        gp: Out: dW/dp (k, 2).
        gq: Out: dW/dq (k, n).
    """
    n = q.shape[0]
    trig0 = 2 + 2 * n  # the first cos feature
    for i in range(A.shape[0]):
        value = A[i, 0] * p[0] + A[i, 1] * p[1]
        for m in range(n):
            value += A[i, 2 + m] * q[m]
        for m in range(n):
            value += A[i, 2 + n + m] * abs(q[m])
        for j in range(n - 1):
            value += A[i, trig0 + 2 * j] * trig[j, 0]
            value += A[i, trig0 + 2 * j + 1] * trig[j, 1]
        W[i] = value + c[i]
        gp[i, 0] = A[i, 0]
        gp[i, 1] = A[i, 1]
        for m in range(n):
            g = A[i, 2 + m] + A[i, 2 + n + m] * np.sign(q[m])
            for j in range(m, n - 1):
                g = g - A[i, trig0 + 2 * j] * trig[j, 1]
                g = g + A[i, trig0 + 2 * j + 1] * trig[j, 0]
            gq[i, m] = g


@numba.njit(cache=True, error_model="numpy")
def law(
    p: Array,
    q: Array,
    w: Array,
    gains: Array,
    beta: Array,
    trig: Array,
    W: Array,
    gp: Array,
    gq: Array,
    J: Array,
    out: Array,
) -> float:
    """u and G at one state from the avoidance values and gradients there; returns V.

    Args:
        p: End-effector position (2,) [m].
        q: Joint angles (n,) [rad].
        w: Joint rates (n,) [rad/s].
        gains: (target x [m], target y [m], alpha_1..alpha_n [1/s], l_1..l_n [m]).
        beta: Control parameters (k,).
        trig: `angles_one` of q (n, 2).
        W: Avoidance values (k,).
        gp: dW/dp (k, 2).
        gq: dW/dq (k, n).
        J: Work space for J(p, q) (2, n).
        out: Out: (u_1..u_n) [rad/s^2], then (G_1..G_n) (2n,).

    Returns:
        V.
    """
    n = q.shape[0]
    e0, e1 = p[0] - gains[0], p[1] - gains[1]
    F = 0.5 * (e0 * e0 + e1 * e1)
    S = 0.0
    sp0 = sp1 = 0.0
    for m in range(n):
        out[n + m] = 0.0  # sum_i beta_i / W_i^2 dW_i/dq_m
    for i in range(beta.shape[0]):
        inv = beta[i] / W[i]
        S += inv
        weight = inv / W[i]
        sp0 += weight * gp[i, 0]
        sp1 += weight * gp[i, 1]
        for m in range(n):
            out[n + m] += weight * gq[i, m]
    dp0 = e0 * (1.0 + S) - F * sp0
    dp1 = e1 * (1.0 + S) - F * sp1
    jacobian_one(p, gains[2 + n : 2 + 2 * n], trig, J)
    rates = 0.0
    for m in range(n):
        G = J[0, m] * dp0 + J[1, m] * dp1 - F * out[n + m]
        out[m] = -gains[2 + m] * w[m] - G
        out[n + m] = G
        rates += w[m] * w[m]
    return F * (1.0 + S) + 0.5 * rates


@numba.njit(cache=True, error_model="numpy")
def ends_rows(lengths: Array, Q: Array, ends: Array) -> None:
    """`ends_one` at r joint-angle rows Q (r, n) into ends (r, n, 2)."""
    trig = np.empty((Q.shape[1], 2))
    for j in range(Q.shape[0]):
        angles_one(Q[j], trig)
        ends_one(lengths, trig, ends[j])


@numba.njit(cache=True, error_model="numpy")
def jacobian_rows(lengths: Array, P: Array, Q: Array, J: Array) -> None:
    """`jacobian_one` at r states P (r, 2), Q (r, n) into J (r, 2, n)."""
    trig = np.empty((Q.shape[1], 2))
    for j in range(Q.shape[0]):
        angles_one(Q[j], trig)
        jacobian_one(P[j], lengths, trig, J[j])


@numba.njit(cache=True, error_model="numpy")
def affine_rows(A: Array, c: Array, P: Array, Q: Array, W: Array, GP: Array, GQ: Array) -> None:
    """`affine_one` at r states P (r, 2), Q (r, n) into W (r, k), GP (r, k, 2), GQ (r, k, n)."""
    trig = np.empty((Q.shape[1], 2))
    for j in range(P.shape[0]):
        angles_one(Q[j], trig)
        affine_one(A, c, P[j], Q[j], trig, W[j], GP[j], GQ[j])


@numba.njit(cache=True, error_model="numpy")
def law_rows(
    P: Array,
    Q: Array,
    Wd: Array,
    gains: Array,
    beta: Array,
    A: Array,
    c: Array,
    affine: bool,
    W: Array,
    GP: Array,
    GQ: Array,
    out: Array,
    V: Array,
) -> None:
    """`law` at r states (P (r, 2), Q and Wd: joint angles and rates (r, n)).

    With `affine`, the avoidance values and gradients are computed here from A, c into
    W, GP, GQ; otherwise they are read from them (the caller evaluated its own functions).
    `out` (r, 2n) receives (u, G) and V (r,) the Lyapunov function.
    """
    n = Q.shape[1]
    trig, J = np.empty((n, 2)), np.empty((2, n))
    for j in range(P.shape[0]):
        angles_one(Q[j], trig)
        if affine:
            affine_one(A, c, P[j], Q[j], trig, W[j], GP[j], GQ[j])
        V[j] = law(P[j], Q[j], Wd[j], gains, beta, trig, W[j], GP[j], GQ[j], J, out[j])


# A parallel region costs microseconds to start: worth it for the thousands of states of
# a sweep, not for the one state of an ODE right-hand side. From this many states on,
# `law_rows_parallel` splits the rows into blocks, each `law_rows`; the caller passes
# numba.get_num_threads(), which compiled code cannot read and still be cached.
PARALLEL_FROM = 512


@numba.njit(cache=True, parallel=True, error_model="numpy")
def law_rows_parallel(
    P: Array,
    Q: Array,
    Wd: Array,
    gains: Array,
    beta: Array,
    A: Array,
    c: Array,
    affine: bool,
    W: Array,
    GP: Array,
    GQ: Array,
    out: Array,
    V: Array,
    blocks: int,
) -> None:
    """`law_rows` on every core: the same rows, in `blocks` blocks (one per thread)."""
    r = P.shape[0]
    for b in numba.prange(blocks):
        lo, hi = b * r // blocks, (b + 1) * r // blocks
        law_rows(
            P[lo:hi],
            Q[lo:hi],
            Wd[lo:hi],
            gains,
            beta,
            A,
            c,
            affine,
            W[lo:hi],
            GP[lo:hi],
            GQ[lo:hi],
            out[lo:hi],
            V[lo:hi],
        )
