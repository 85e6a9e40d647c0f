"""The geometry every law computes with, compiled: kinematics, affine functions, paths
and the nearest point of a link, for one state or rows of states.

numba compiles these functions (cached on disk beside this file; NumPy's error model,
so that 1 / 0 is inf as in NumPy and a state outside D(V) gives inf or nan, not an
error). The laws' compiled code (`controller.laws.lyapunov_compiled`, the CBF law's,
the potential field's) and the batched integrator call them. Every function takes the
joint angles as an array q (n,) and loops over the n joints: one implementation for
every arm of 2 to 12 links. With phi_j = q_1 + ... + q_j the absolute angle of link j
and u_j = (cos phi_j, sin phi_j):

    FK(q)   = sum_j l_j u_j                     (the far end of link k: the sum to k)
    J(p, q) = [(-p_y, p_x), sum_{j>=2} l_j u_j', ..., l_n u_n'],  u_j' = (-sin, cos) phi_j

J's first column is the paper's (-p_y, p_x) of the carried end-effector state p
(equation (2)), so that the law's dV/dt = -sum_k alpha_k w_k^2 holds exactly even when
p starts off FK(q); column k >= 2 is d FK / d q_k. The affine avoidance functions are
W = a . phi(p, q) + c over the features

    phi = (p_x, p_y, q_1..q_n, |q_1|..|q_n|, cos phi_1, sin phi_1, .., cos phi_{n-1},
           sin phi_{n-1})                                     (4 n features)

(`controller.avoidance`): for n = 2 the paper's eight, (p_x, p_y, q1, q2, |q1|, |q2|,
cos q1, sin q1). The far end of link k < n is sum_{j<=k} l_j u_j, linear in them with
the lengths in the coefficients.

Sums run from the shoulder out, in the order of the paper's two-link formulas: a
two-link arm adds the same terms in the same order as they do.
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
def path_one(path: Array, t: float, c: Array) -> None:
    """An obstacle's centre and its rates at time t (`controller.paths`): with path =
    (a_x, a_y, v_x, v_y, r, omega, phase) and theta = omega t + phase,

        c   = a + v t + r (cos theta, sin theta)
        c'  = v + r omega (-sin theta, cos theta)
        c'' = -r omega^2 (cos theta, sin theta)

    Args:
        path: The path's coefficients (7,).
        t: Time [s].
        c: Out: c, c', c'' (3, 2) [m, m/s, m/s^2].
    """
    c[0, 0], c[0, 1], c[1, 0], c[1, 1], c[2, 0], c[2, 1] = path_at(path, t)


@numba.njit(cache=True, error_model="numpy")
def path_at(path: Array, t: float) -> tuple[float, float, float, float, float, float]:
    """`path_one`'s c, c' and c'' as six numbers (c_x, c_y, c'_x, c'_y, c''_x, c''_y),
    for code that keeps them in registers rather than an array."""
    theta = path[5] * t + path[6]
    r, omega = path[4], path[5]
    cos, sin = math.cos(theta), math.sin(theta)
    return (
        path[0] + path[2] * t + r * cos,
        path[1] + path[3] * t + r * sin,
        path[2] - r * omega * sin,
        path[3] + r * omega * cos,
        -r * omega * omega * cos,
        -r * omega * omega * sin,
    )


@numba.njit(cache=True, error_model="numpy")
def path_rows(path: Array, T: Array, out: Array) -> None:
    """`path_one` at times T (r,) into out (r, 3, 2)."""
    for j in range(T.shape[0]):
        path_one(path, T[j], out[j])


@numba.njit(cache=True, error_model="numpy")
def nearest_at(
    lengths: Array, ends: Array, k: int, cx: float, cy: float
) -> tuple[float, float, float]:
    """The point of link k (from 0) nearest (cx, cy) [m]: s* = x_k + s (x_(k+1) - x_k),
    with the segment parameter s = (c - x_k) . d / |d|^2 clamped to [0, 1], d = x_(k+1) -
    x_k, x_0 the shoulder; returns (s, s*_x, s*_y).

    Args:
        lengths: Link lengths (n,) [m].
        ends: `ends_one` of the joint angles (n, 2) [m].
        k: The link, counted from 0.
        cx, cy: The point [m].
    """
    x0 = 0.0 if k == 0 else ends[k - 1, 0]
    y0 = 0.0 if k == 0 else ends[k - 1, 1]
    dx, dy = ends[k, 0] - x0, ends[k, 1] - y0
    s = ((cx - x0) * dx + (cy - y0) * dy) / (lengths[k] * lengths[k])
    s = min(max(s, 0.0), 1.0)
    return s, x0 + s * dx, y0 + s * dy


@numba.njit(cache=True, error_model="numpy")
def start_rates_one(
    lengths: Array, w: Array, trig: Array, k: int
) -> tuple[float, float, float, float, float]:
    """The rates of x_k, the start of link k (from 0), with q'' = 0: x_k' = sum_{j<k}
    l_j s_j perp(u_j) [m/s] and x_k'' = -sum_{j<k} l_j s_j^2 u_j [m/s^2], s_j = w_1 + ...
    + w_j the rate of phi_j; returns (x_k', x_k'', s_k), s_k the rate of link k's angle.

    Args:
        lengths: Link lengths (n,) [m].
        w: Joint rates (n,) [rad/s].
        trig: `angles_one` of the joint angles (n, 2).
        k: The link, counted from 0.
    """
    vx = vy = ax = ay = rate = 0.0
    for j in range(k):
        rate += w[j]
        vx -= lengths[j] * rate * trig[j, 1]
        vy += lengths[j] * rate * trig[j, 0]
        ax -= lengths[j] * rate * rate * trig[j, 0]
        ay -= lengths[j] * rate * rate * trig[j, 1]
    return vx, vy, ax, ay, rate + w[k]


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
