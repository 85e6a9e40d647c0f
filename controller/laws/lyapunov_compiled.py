"""The paper's law compiled: u, G and V at one state or at rows of states.

The maths (`controller.laws.lyapunov`), with e = p - p*, F = 1/2 |e|^2 and
S = sum_i beta_i / W_i:

    dV/dp   = e (1 + S) - F sum_i beta_i / W_i^2 dW_i/dp
    dV/dq   =           - F sum_i beta_i / W_i^2 dW_i/dq
    G       = J(p, q)^T dV/dp + dV/dq
    u       = -alpha * w - G
    V       = F (1 + S) + 1/2 |w|^2

from the avoidance values and gradients (`controller.obstacles.rows.avoidance_one`) and J(p, q)
(`controller.compiled.jacobian_one`). `law` is one state (the law's kernel calls it for
the physics loop, the batched integrator at each stage); `law_rows` and
`law_rows_parallel` are rows of states (`LyapunovController.evaluate`). Sums over the
joints run from the shoulder out, in the order of the paper's two-link formulas: a
two-link arm adds the same terms in the same order as they do. numba compiles them,
cached on disk beside this file, with NumPy's error model (1 / 0 is inf, as in NumPy).
"""

from __future__ import annotations

import numba
import numpy as np

from controller.compiled import angles_one, jacobian_one
from controller.obstacles.rows import avoidance_one
from controller.types import Array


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
def law_rows(
    P: Array,
    Q: Array,
    Wd: Array,
    T: Array,
    gains: Array,
    beta: Array,
    A: Array,
    c: Array,
    Ob: Array,
    kinds: Array,
    compiled: bool,
    W: Array,
    GP: Array,
    GQ: Array,
    out: Array,
    V: Array,
) -> None:
    """`law` at r states (P (r, 2), Q and Wd: joint angles and rates (r, n), times T (r,)).

    With `compiled`, the avoidance values and gradients are computed here from A, c, Ob
    and the obstacle kinds' code (`avoidance_one`) into W, GP, GQ; otherwise they are
    read from them (the caller evaluated its own functions). `out` (r, 2n) receives
    (u, G) and V (r,) the Lyapunov function.
    """
    n = Q.shape[1]
    trig, ends, J, wt = np.empty((n, 2)), np.empty((n, 2)), np.empty((2, n)), np.empty(Ob.shape[0])
    lengths = gains[2 + n : 2 + 2 * n]
    for j in range(P.shape[0]):
        angles_one(Q[j], trig)
        if compiled:
            avoidance_one(
                A, c, Ob, kinds, lengths, P[j], Q[j], T[j], trig, ends, W[j], GP[j], GQ[j], wt
            )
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
    T: Array,
    gains: Array,
    beta: Array,
    A: Array,
    c: Array,
    Ob: Array,
    kinds: Array,
    compiled: bool,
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
            T[lo:hi],
            gains,
            beta,
            A,
            c,
            Ob,
            kinds,
            compiled,
            W[lo:hi],
            GP[lo:hi],
            GQ[lo:hi],
            out[lo:hi],
            V[lo:hi],
        )
