"""The box, an obstacle kind (`controller.obstacles.kind`): a rectangle, fixed, moving
and spinning, kept off each link of an n-link arm; `kind = "box"` in a scenario file,
with its `size` (width, height) [m], `angle` [deg] and `spin` [deg/s].

A box of half width and half height a, b, whose centre follows a path c(t)
(`controller.paths`) and whose first axis makes the angle theta(t) = theta_0 + omega t
with the world x axis (anticlockwise; omega its constant spin), is kept off link k, the
segment x(s) = x_k + s (x_(k+1) - x_k), s in [0, 1] (x_k the shoulder for the first
link), by

    W_k(q, t) = (G*/4)^(1/8) - 1   [dimensionless],     G* = min_{s in [0, 1]} G(x'(s)),
    G(X, Y)   = u^8 + v^8 + u^2 + v^2,   u = X / A, v = Y / B,   A = a + m, B = b + m,

with x' = (X, Y) = R(-theta) (x - c) a point in the box's frame and m the link's margin
(its radius plus a gap). Write psi(G) = (G/4)^(1/8), so W = psi(G*) - 1.

- G <= 4 on the rectangle [-A, A] x [-B, B] (u^8 + u^2 <= 2 where |u| <= 1), so W > 0
  means the link's axis misses the rectangle, which holds the box inflated by the
  margin: the capsule of radius m about the link misses the box. The level set G = 4
  passes through the corners (u, v) = (1, 1); on a face axis (v = 0) it lies at
  u = 1.1330408932882954, the root of u^8 + u^2 = 4: a superellipse just outside the
  inflated box, with W = psi(u^8 + u^2) - 1 there.
- G is strongly convex along every line (u^8, v^8 are convex and u^2 + v^2 adds at
  least 2 (d_X^2 / A^2 + d_Y^2 / B^2) to the second derivative along a direction d), so
  the minimiser s* of phi(s) = G(x'(s)) over [0, 1] is unique for every pose, a link
  parallel to a face included. (The plain distance to a flat-faced box has a whole
  segment of nearest points there, and a gradient that jumps as the link turns through
  the parallel: this function is smooth through it.)
- By Danskin's theorem W is C^1 in (q, t) wherever G* > 0 (everywhere but a link
  through the centre, deep inside, where W = -1 and the gradient is not defined), with
  the gradient of G at s* held fixed. Since phi'' > 0, the implicit function theorem
  makes s* smooth where it is interior, so W is C^2 but where s* arrives at an end of
  the link, where its second derivatives jump (as the disc's do): the CBF curvature is
  the one-sided value of the case at (q, t).

s* is the minimiser of phi(s) = G(x'_0 + s d') over [0, 1], d' = R(-theta) (x_(k+1) -
x_k) the link in the box's frame (`controller.obstacles.superellipse.nearest`), where
grad G and the Hessian H of G are `superellipse.shape`'s.

Derivatives, with psi' = psi / (8 G), psi'' = -7 psi / (64 G^2), x* = x(s*), perp(x, y)
= (-y, x) (which commutes with rotations) and j_m the position of joint m (from 0: the
shoulder, then x_m):

    dW/dq_m = psi'(G*) grad G . R(-theta) perp(x* - j_m)   for m <= k, 0 beyond
    dW/dt   = psi'(G*) grad G . (R(-theta) (-c') - omega perp(x*'))   (at fixed q)
    dW/dp   = 0                                  (W depends on the links, not on p)

the second since a world vector v seen in the box's frame, v' = R(-theta) v, changes as
R(-theta) dv/dt - omega perp(v'), and here v = x* - c with dv/dt = -c' at fixed q.

The curvature c_h is the second derivative of tau -> W(q + tau w, t + tau) at tau = 0
(q'' = 0, theta'' = 0). With phi_j = q_1 + ... + q_j, its rate s_j = w_1 + ... + w_j and
u_j = (cos phi_j, sin phi_j), the points of the chain move as

    x_m'  =  sum_{j<m} l_j s_j perp(u_j),     x_m'' = -sum_{j<m} l_j s_j^2 u_j,

and x(s) as the same combination of x_k and x_(k+1). For Phi(s, tau) = G(x'(s, tau)),
v = x(s) - c and its rates v_tau = x(s)' - c', v_tautau = x(s)'' - c'':

    x'_tau       = R(-theta) v_tau - omega perp(x')
    x'_tautau    = R(-theta) v_tautau - 2 omega perp(R(-theta) v_tau) - omega^2 x'
    d/dtau d'    = (s_k - omega) perp(d')        (the link turns at s_k, the box at omega)
    Phi_tau      = grad G . x'_tau,      Phi_tautau = x'_tau^T H x'_tau + grad G . x'_tautau
    Phi_ss       = d'^T H d',            Phi_stau   = d'^T H x'_tau + grad G . d/dtau d'

and g(tau) = min_s Phi: g' = Phi_tau; g'' = Phi_tautau - Phi_stau^2 / Phi_ss for s*
inside the link (s*' = -Phi_stau / Phi_ss), Phi_tautau at s* = 0 or 1. So

    c_h = psi''(G*) g'^2 + psi'(G*) g''.

Rows (`OBSTACLE_COLUMNS` wide): the kind, the link counted from 0, then A and B [m],
theta_0 [rad], omega [rad/s], the path's seven coefficients
(`controller.compiled.path_one`) and cos theta_0, sin theta_0, zeros after them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numba
import numpy as np

from controller.compiled import path_at, start_rates_one
from controller.obstacles.kind import (
    LINK,
    PARAMETERS,
    Field,
    Obstacle,
    RectangleFootprint,
    register,
)
from controller.obstacles.superellipse import (
    FACE_LEVEL,
    eighth_root,
    gauge,
    gauge_rows,
    nearest,
    shape,
)
from controller.params import ParameterError
from controller.paths import Path
from controller.types import Array, BoolArray

# The columns of a box's row after the kind and the link: A and B, the half width and
# half height plus the link's margin [m] (both > 0), theta_0 the box's angle at t = 0
# [rad], its spin omega [rad/s], the centre's path (`path_one`, seven coefficients), then
# cos and sin of theta_0 (a box that does not turn takes its frame from them, without
# a cosine and a sine a call).
BOX_LINK = LINK
BOX_A, BOX_B, BOX_ANGLE, BOX_SPIN = PARAMETERS, PARAMETERS + 1, PARAMETERS + 2, PARAMETERS + 3
BOX_PATH = PARAMETERS + 4
BOX_COS, BOX_SIN = BOX_PATH + 7, BOX_PATH + 8
BOX_COLUMNS = BOX_SIN + 1  # the columns a box's row uses; zeros after them

# The smallest width or height a box may have [m]: far below any box a scenario means,
# far above where u = X / A would overflow u^8 (near 1e-38 m, for a link metres off).
MIN_SIZE = 1e-6


# Inlined, as `nearest` in it: as calls, their arguments and returns cost a row more than
# its search.
@numba.njit(cache=True, error_model="numpy", inline="always")
def _link_in_frame(
    row: Array, ends: Array, t: float, cx: float, cy: float
) -> tuple[int, float, float, float, float, float, float, float, float, float, float, float]:
    """Link k of the row and the box of centre (cx, cy) [m] at time t: (k, cos theta,
    sin theta, x_k, d = x_(k+1) - x_k in the world [m], d' = R(-theta) d [m], s*, and
    x(s*) in the box's frame [m])."""
    k = int(row[BOX_LINK])
    if row[BOX_SPIN] == 0.0:
        cos, sin = row[BOX_COS], row[BOX_SIN]
    else:
        theta = row[BOX_ANGLE] + row[BOX_SPIN] * t
        cos, sin = math.cos(theta), math.sin(theta)
    x0 = 0.0 if k == 0 else ends[k - 1, 0]
    y0 = 0.0 if k == 0 else ends[k - 1, 1]
    dx, dy = ends[k, 0] - x0, ends[k, 1] - y0
    # The link's start and direction in the box's frame, R(-theta) (x_k - c) and d'.
    X0 = cos * (x0 - cx) + sin * (y0 - cy)
    Y0 = -sin * (x0 - cx) + cos * (y0 - cy)
    dX, dY = cos * dx + sin * dy, -sin * dx + cos * dy
    iA, iB = 1.0 / row[BOX_A], 1.0 / row[BOX_B]
    s = nearest(X0 * iA, Y0 * iB, dX * iA, dY * iB)
    return k, cos, sin, x0, y0, dx, dy, dX, dY, s, X0 + s * dX, Y0 + s * dY


@numba.njit(cache=True, error_model="numpy")
def box_value(row: Array, lengths: Array, ends: Array, t: float, gq: Array, rate: Array) -> float:
    """W of one link and one box at time t [s] (dimensionless); dW/dq into gq (n,)
    [1/rad] and dW/dt at fixed q into rate[0] [1/s] (the module docstring).

    Args:
        row: The box's row (16,): `BOX_LINK`, `BOX_A`, ... .
        lengths: Link lengths (n,) [m].
        ends: `controller.compiled.ends_one` of the joint angles (n, 2) [m].
        t: Time [s].
        gq: Out: dW/dq (n,) [1/rad].
        rate: Out: dW/dt at fixed q, in rate[0] [1/s].
    """
    n = lengths.shape[0]
    # Products with 1 / A, 1 / B and 1 / (8 G), which need not wait on s*, G and psi.
    iA, iB, spin = 1.0 / row[BOX_A], 1.0 / row[BOX_B], row[BOX_SPIN]
    cx, cy, vcx, vcy, _, _ = path_at(row[BOX_PATH:], t)
    k, cos, sin, x0, y0, dx, dy, _, _, s, X, Y = _link_in_frame(row, ends, t, cx, cy)
    G, gu, gv = gauge(X * iA, Y * iB)
    gX, gY = gu * iA, gv * iB
    slope = 0.125 / G
    psi = eighth_root(0.25 * G)
    slope *= psi  # psi'(G*) = psi / (8 G)
    px, py = x0 + s * dx, y0 + s * dy  # x* in the world
    for m in range(n):
        if m > k:
            gq[m] = 0.0
            continue
        rx = px - (0.0 if m == 0 else ends[m - 1, 0])
        ry = py - (0.0 if m == 0 else ends[m - 1, 1])
        # x* turns about joint m: grad G . perp(R(-theta) (x* - j_m)).
        RX, RY = cos * rx + sin * ry, -sin * rx + cos * ry
        gq[m] = slope * (-gX * RY + gY * RX)
    # x*' at fixed q: R(-theta) (-c') - omega perp(x*').
    tX = -(cos * vcx + sin * vcy) + spin * Y
    tY = -(-sin * vcx + cos * vcy) - spin * X
    rate[0] = slope * (gX * tX + gY * tY)
    return psi - 1.0


@numba.njit(cache=True, error_model="numpy")
def box_curvature(
    row: Array, lengths: Array, q: Array, w: Array, t: float, trig: Array, ends: Array
) -> float:
    """c_h of one link and one box at (q, w) and time t [1/s^2] (the module docstring),
    the one-sided value of the case of s* at (q, t).

    Args:
        row: The box's row (16,).
        lengths: Link lengths (n,) [m].
        q: Joint angles (n,) [rad].
        w: Joint rates (n,) [rad/s].
        t: Time [s].
        trig: `controller.compiled.angles_one` of q (n, 2).
        ends: `controller.compiled.ends_one` of q (n, 2) [m].
    """
    A, B, spin = row[BOX_A], row[BOX_B], row[BOX_SPIN]
    cx, cy, vcx, vcy, acx, acy = path_at(row[BOX_PATH:], t)
    k, cos, sin, _, _, dx, dy, dX, dY, s, X, Y = _link_in_frame(row, ends, t, cx, cy)
    G, gX, gY, hX, hY = shape(X, Y, A, B)
    vx, vy, ax, ay, turn = start_rates_one(lengths, w, trig, k)  # x_k', x_k'' and s_k
    # v = x(s*) - c and its rates: x(s)' = x_k' + s d', d' = s_k perp(d), d'' = -s_k^2 d.
    vx += s * turn * -dy - vcx
    vy += s * turn * dx - vcy
    ax -= s * turn * turn * dx + acx
    ay -= s * turn * turn * dy + acy
    RvX, RvY = cos * vx + sin * vy, -sin * vx + cos * vy
    RaX, RaY = cos * ax + sin * ay, -sin * ax + cos * ay
    # x'_tau and x'_tautau: the world's rates seen from the spinning frame.
    tX, tY = RvX + spin * Y, RvY - spin * X
    aX = RaX + 2.0 * spin * RvY - spin * spin * X
    aY = RaY - 2.0 * spin * RvX - spin * spin * Y
    g1 = gX * tX + gY * tY
    g2 = hX * tX * tX + hY * tY * tY + gX * aX + gY * aY
    if 0.0 < s < 1.0:  # s* moves along the link: the envelope's correction
        spin_d = turn - spin  # d' turns at s_k - omega in the box's frame
        ss = hX * dX * dX + hY * dY * dY
        st = hX * dX * tX + hY * dY * tY + spin_d * (-gX * dY + gY * dX)
        g2 -= st * st / ss
    psi = eighth_root(0.25 * G)
    return -7.0 * psi / (64.0 * G * G) * g1 * g1 + psi / (8.0 * G) * g2


@register
@dataclass(frozen=True)
class Box(Obstacle):
    """A box obstacle, `kind = "box"`: a rectangle spanning the arm's plane as the walls
    do, fixed, moving and turning.

    Attributes:
        name: Its key in scenario files, reports and contact records ("shelf").
        size: Its width and height along its own axes [m].
        path: Where its centre is at each time.
        angle: Its first axis from the x axis at t = 0, anticlockwise [deg].
        spin: The rate at which it turns, anticlockwise [deg/s].
    """

    kind: ClassVar[str] = "box"
    fields: ClassVar[tuple[Field, ...]] = (
        Field("size", "its width, height [m]", count=2, positive=True),
        Field("angle", "its angle [deg]", default=0.0),
        Field("spin", "its spin [deg/s]", default=0.0),
    )
    unit: ClassVar[str] = "1"
    value = box_value
    curvature = box_curvature

    name: str
    size: tuple[float, float]
    path: Path
    angle: float = 0.0
    spin: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.size, tuple) or len(self.size) != 2:
            raise ParameterError(
                f"size of {self.name} must be (width, height) [m], got {self.size!r}"
            )
        super().__post_init__()
        if not min(self.size) >= MIN_SIZE:
            raise ParameterError(
                f"size of {self.name} must be at least {MIN_SIZE:g} m each, got {list(self.size)}"
            )

    @property
    def half(self) -> tuple[float, float]:
        """Half its width and height [m]."""
        return 0.5 * self.size[0], 0.5 * self.size[1]

    @property
    def speed(self) -> float:
        return self.path.speed + abs(math.radians(self.spin)) * math.hypot(*self.half)

    @property
    def turning(self) -> tuple[float, float]:
        """Its angle at t = 0 within a turn, so that a large `angle` leaves the spin's
        digits in theta(t) [rad], and its spin [rad/s]."""
        return math.radians(math.fmod(self.angle, 360.0)), math.radians(self.spin)

    def parameters(self, margin: float) -> tuple[float, ...]:
        a, b = self.half
        angle, spin = self.turning
        turned = (math.cos(angle), math.sin(angle))
        return (a + margin, b + margin, angle, spin, *self.path.coefficients, *turned)

    def footprint(self, t: float | Array) -> RectangleFootprint:
        angle, spin = self.turning
        return RectangleFootprint(self.path.position(t), self.half, angle + spin * np.asarray(t))

    def covers(self, point: Array, margin: float, t: float | Array) -> BoolArray:
        """Inside the zero level of G with the margin, G <= 4 (the module docstring), a
        superellipse just outside the footprint grown by the margin."""
        X, Y = self.footprint(t).local(point)
        dims = np.shape(X)
        X = np.ascontiguousarray(X, np.float64).reshape(-1)
        Y = np.ascontiguousarray(Y, np.float64).reshape(-1)
        a, b = self.half
        G = np.empty_like(X)
        gauge_rows(X, Y, a + margin, b + margin, G)
        return (G <= 4.0).reshape(dims)

    def level(self, margin: float, clearance: float) -> float:
        """W at `clearance` [m] beyond its zero level on the axis of the faces of its
        shorter side (A the shorter of A, B; u = FACE_LEVEL + clearance / A): from each
        face the push starts at least `clearance` off that level."""
        A = min(self.half) + margin
        u = FACE_LEVEL + clearance / A
        return float((0.25 * (u**8 + u**2)) ** 0.125 - 1.0)

    def describe(self) -> str:
        width, height = self.size
        turns = f", turning {self.spin:g} deg/s" if self.spin else ""
        return f"{width:g} m x {height:g} m at {self.angle:g} deg{turns}"
