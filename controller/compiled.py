"""The control law compiled: one definition of u(p, q, w), for one state or a batch.

numba compiles these functions (cached on disk beside this file; NumPy's error model,
so that 1 / 0 is inf as in NumPy and a state outside D(V) gives inf or nan, not an
error). `LyapunovController` calls them on batches, the kinematic right-hand side and
the batched integrator through it, and the physics loop (`sim.physics.compiled`) calls
`law` inside its own compiled loop, one state per physics step. The maths, with
e = p - p*, F = 1/2 |e|^2 and S = sum_i beta_i / W_i:

    dV/dp = e (1 + S) - F sum_i beta_i / W_i^2 dW_i/dp
    dV/dq =           - F sum_i beta_i / W_i^2 dW_i/dq
    G     = J(p, q)^T dV/dp + dV/dq,   J = [[-p_y, -l2 sin(q1 + q2)], [p_x, l2 cos(q1 + q2)]]
    u     = -alpha * w - G
    V     = F (1 + S) + 1/2 |w|^2

and the affine avoidance functions W = a . phi(p, q) + c over the features
phi = (p_x, p_y, q1, q2, |q1|, |q2|, cos q1, sin q1) (`controller.avoidance`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from controller.types import Array


@numba.njit(cache=True, error_model="numpy")
def fk_one(l1: float, l2: float, q0: float, q1: float, out: Array) -> None:
    """End-effector position (out[0], out[1]) = l1 (cos q1, sin q1) + l2 (cos, sin)(q1 + q2).

    Equation (1) of the paper; `controller.kinematics.forward_kinematics` is this on a batch.
    """
    q12 = q0 + q1
    out[0] = l1 * math.cos(q0) + l2 * math.cos(q12)
    out[1] = l1 * math.sin(q0) + l2 * math.sin(q12)


@numba.njit(cache=True, error_model="numpy")
def affine_one(
    A: Array, c: Array, p0: float, p1: float, q0: float, q1: float, W: Array, gp: Array, gq: Array
) -> None:
    """W, dW/dp and dW/dq of the affine functions (A (k, 8), c (k,)) at one state.

    dW/dq = a . dphi/dq: (1, 0) for q1, (0, 1) for q2, (sign q1, 0) for |q1|,
    (0, sign q2) for |q2|, (-sin q1, 0) for cos q1 and (cos q1, 0) for sin q1.

    Args:
        A: Coefficients, one row per function (k, 8).
        c: Offsets (k,).
        p0: End-effector x [m].
        p1: End-effector y [m].
        q0: Joint angle theta1 [rad].
        q1: Joint angle theta2 [rad].
        W: Out: values (k,).
        gp: Out: dW/dp (k, 2).
        gq: Out: dW/dq (k, 2).
    """
    c1, s1 = math.cos(q0), math.sin(q0)
    a0, a1 = abs(q0), abs(q1)
    sg0, sg1 = np.sign(q0), np.sign(q1)
    for i in range(A.shape[0]):
        W[i] = (
            A[i, 0] * p0
            + A[i, 1] * p1
            + A[i, 2] * q0
            + A[i, 3] * q1
            + A[i, 4] * a0
            + A[i, 5] * a1
            + A[i, 6] * c1
            + A[i, 7] * s1
            + c[i]
        )
        gp[i, 0] = A[i, 0]
        gp[i, 1] = A[i, 1]
        gq[i, 0] = A[i, 2] + A[i, 4] * sg0 - A[i, 6] * s1 + A[i, 7] * c1
        gq[i, 1] = A[i, 3] + A[i, 5] * sg1


@numba.njit(cache=True, error_model="numpy")
def law(
    p0: float,
    p1: float,
    q0: float,
    q1: float,
    w0: float,
    w1: float,
    gains: Array,
    beta: Array,
    W: Array,
    gp: Array,
    gq: Array,
    out: Array,
) -> float:
    """u and G at one state from the avoidance values and gradients there; returns V.

    Args:
        p0: End-effector x [m].
        p1: End-effector y [m].
        q0: Joint angle theta1 [rad].
        q1: Joint angle theta2 [rad].
        w0: Joint rate omega1 [rad/s].
        w1: Joint rate omega2 [rad/s].
        gains: (target x [m], target y [m], alpha1 [1/s], alpha2 [1/s], l2 [m]).
        beta: Control parameters (k,).
        W: Avoidance values (k,).
        gp: dW/dp (k, 2).
        gq: dW/dq (k, 2).
        out: Out: (u1, u2) [rad/s^2], then (G1, G2).

    Returns:
        V.
    """
    e0, e1 = p0 - gains[0], p1 - gains[1]
    F = 0.5 * (e0 * e0 + e1 * e1)
    S = 0.0
    sp0 = sp1 = sq0 = sq1 = 0.0
    for i in range(beta.shape[0]):
        inv = beta[i] / W[i]
        S += inv
        weight = inv / W[i]
        sp0 += weight * gp[i, 0]
        sp1 += weight * gp[i, 1]
        sq0 += weight * gq[i, 0]
        sq1 += weight * gq[i, 1]
    dp0 = e0 * (1.0 + S) - F * sp0
    dp1 = e1 * (1.0 + S) - F * sp1
    q12 = q0 + q1
    l2 = gains[4]
    G0 = -p1 * dp0 + p0 * dp1 - F * sq0
    G1 = -l2 * math.sin(q12) * dp0 + l2 * math.cos(q12) * dp1 - F * sq1
    out[0] = -gains[2] * w0 - G0
    out[1] = -gains[3] * w1 - G1
    out[2] = G0
    out[3] = G1
    return F * (1.0 + S) + 0.5 * (w0 * w0 + w1 * w1)


@numba.njit(cache=True, error_model="numpy")
def fk_rows(l1: float, l2: float, Q: Array, P: Array) -> None:
    """`fk_one` at n joint-angle pairs Q (n, 2) into P (n, 2)."""
    for j in range(Q.shape[0]):
        fk_one(l1, l2, Q[j, 0], Q[j, 1], P[j])


@numba.njit(cache=True, error_model="numpy")
def affine_rows(A: Array, c: Array, P: Array, Q: Array, W: Array, GP: Array, GQ: Array) -> None:
    """`affine_one` at n states P (n, 2), Q (n, 2) into W (n, k), GP, GQ (n, k, 2)."""
    for j in range(P.shape[0]):
        affine_one(A, c, P[j, 0], P[j, 1], Q[j, 0], Q[j, 1], W[j], GP[j], GQ[j])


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
    """`law` at n states (P, Q, Wd: joint rates, each (n, 2)).

    With `affine`, the avoidance values and gradients are computed here from A, c into
    W, GP, GQ; otherwise they are read from them (the caller evaluated its own functions).
    `out` (n, 4) receives (u, G) and V (n,) the Lyapunov function.
    """
    for j in range(P.shape[0]):
        if affine:
            affine_one(A, c, P[j, 0], P[j, 1], Q[j, 0], Q[j, 1], W[j], GP[j], GQ[j])
        V[j] = law(
            P[j, 0],
            P[j, 1],
            Q[j, 0],
            Q[j, 1],
            Wd[j, 0],
            Wd[j, 1],
            gains,
            beta,
            W[j],
            GP[j],
            GQ[j],
            out[j],
        )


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
    n = P.shape[0]
    for b in numba.prange(blocks):
        lo, hi = b * n // blocks, (b + 1) * n // blocks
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
