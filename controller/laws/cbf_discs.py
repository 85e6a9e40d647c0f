"""The CBF law's barriers of discs, fixed or moving: h = W(q, t) of one link and one disc.

For link k from x_k to x_(k+1) (x_1 the shoulder) and a disc whose centre follows c(t)
(`controller.obstacles`), h = W = 1/2 (|c(t) - s*|^2 - R^2), s* the point of the link
nearest c. Along the motion, with q' = w,

    h'  = a . w + h_t,          a = dh/dq (`disc_one`'s gradient; dW/dp = 0),
                                h_t = dh/dt at fixed q = (c - s*) . c'
    h'' = a . u + c_h,          c_h = w^T (d^2h/dq^2) w + 2 w . d/dt(dh/dq) + d^2h/dt^2,

c_h the curvature of h along the line (q + tau w, t + tau) with q'' = 0: the second
derivative of tau -> h(q + tau w, t + tau) at tau = 0. W is C^1 but not C^2 (its
Hessian jumps where s* reaches a link's end), so c_h is computed for the case of the
nearest point at (q, t), each case in closed form. h' stays continuous where c_h jumps,
so the exponential CBF row, an inequality on h'' wherever it exists, still keeps h
above its floor through the switch. With phi_j = q_1 + ... + q_j, its rate
s_j = w_1 + ... + w_j, u_j = (cos phi_j, sin phi_j) and perp(x, y) = (-y, x), the points
of the chain move, with q'' = 0, as

    x_m'  =  sum_{j<m} l_j s_j perp(u_j),     x_m'' = -sum_{j<m} l_j s_j^2 u_j.

- s* inside the link (0 < s < 1): |c - s*| = |e|, e = d . nu the signed distance of c
  from the link's line, d = c - x_k and nu = perp(u_k), whose rates are nu' = -s_k u_k
  and nu'' = -s_k^2 nu. So h = 1/2 (e^2 - R^2) and

      e'  = d' . nu - s_k d . u_k
      e'' = d'' . nu - 2 s_k d' . u_k - s_k^2 e
      c_h = e'^2 + e e'',              d' = c' - x_k', d'' = c'' - x_k''.

- s* at an end P (x_k for s = 0, x_(k+1) for s = 1): h = 1/2 (|r|^2 - R^2), r = c - P,
  and c_h = |r'|^2 + r . r'', r' = c' - P', r'' = c'' - P''.

A fixed disc has c' = c'' = 0: h_t = 0 and c_h = w^T (d^2h/dq^2) w. The nearest point and
the values, gradient and rate of W are `controller.compiled.nearest_one` and `disc_one`'s,
the code the Lyapunov law and the physics loop use.
"""

from __future__ import annotations

import numba
import numpy as np

from controller.compiled import (
    DISC_LINK,
    DISC_PATH,
    angles_one,
    disc_one,
    ends_one,
    nearest_one,
    path_one,
)
from controller.types import Array


@numba.njit(cache=True, error_model="numpy")
def disc_barriers_one(
    D: Array, lengths: Array, q: Array, w: Array, t: float, h: Array, a: Array, ht: Array, c: Array
) -> None:
    """h, a = dh/dq, h_t and c_h (module docstring) of the disc rows D at one state.

    Args:
        D: Disc rows (k, 9) (`controller.compiled.disc_one`).
        lengths: Link lengths (n,) [m].
        q: Joint angles (n,) [rad].
        w: Joint rates (n,) [rad/s].
        t: Time [s].
        h: Out: W (k,) [m^2].
        a: Out: dW/dq (k, n) [m^2/rad].
        ht: Out: dW/dt at fixed q (k,) [m^2/s].
        c: Out: the curvature c_h (k,) [m^2/s^2].
    """
    n = q.shape[0]
    trig, ends, gp = np.empty((n, 2)), np.empty((n, 2)), np.empty((D.shape[0], 2))
    angles_one(q, trig)
    ends_one(lengths, trig, ends)
    disc_one(D, lengths, ends, t, h, gp, a, ht)
    path, near = np.empty((3, 2)), np.empty(2)
    for i in range(D.shape[0]):
        k = int(D[i, DISC_LINK])
        path_one(D[i, DISC_PATH:], t, path)
        s = nearest_one(lengths, ends, k, path[0], near)
        # x_k' and x_k'' summed over the links before k, and s_(k-1), then s_k.
        vx = vy = ax = ay = rate = 0.0
        for j in range(k):
            rate += w[j]
            vx -= lengths[j] * rate * trig[j, 1]
            vy += lengths[j] * rate * trig[j, 0]
            ax -= lengths[j] * rate * rate * trig[j, 0]
            ay -= lengths[j] * rate * rate * trig[j, 1]
        rate += w[k]
        ux, uy, length = trig[k, 0], trig[k, 1], lengths[k]
        x0 = 0.0 if k == 0 else ends[k - 1, 0]
        y0 = 0.0 if k == 0 else ends[k - 1, 1]
        dx, dy = path[0, 0] - x0, path[0, 1] - y0  # d = c - x_k and its rates
        dvx, dvy = path[1, 0] - vx, path[1, 1] - vy
        dax, day = path[2, 0] - ax, path[2, 1] - ay
        if 0.0 < s < 1.0:
            e = -dx * uy + dy * ux
            e1 = (-dvx * uy + dvy * ux) - rate * (dx * ux + dy * uy)
            e2 = (-dax * uy + day * ux) - 2.0 * rate * (dvx * ux + dvy * uy) - rate * rate * e
            c[i] = e1 * e1 + e * e2
            continue
        if s >= 1.0:  # r = c - x_(k+1), x_(k+1) = x_k + l_k u_k
            dx, dy = dx - length * ux, dy - length * uy
            dvx, dvy = dvx + length * rate * uy, dvy - length * rate * ux
            dax, day = dax + length * rate * rate * ux, day + length * rate * rate * uy
        c[i] = dvx * dvx + dvy * dvy + dx * dax + dy * day
