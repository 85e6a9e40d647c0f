"""The disc, an obstacle kind (`controller.obstacles.kind`): fixed or moving, the first
kind written as a plug-in.

A disc of radius R whose centre follows a path c(t) (`controller.paths`) is kept off
link k, the segment from x_k (the shoulder for k = 1) to x_(k+1), by

    W_k(q, t) = 1/2 (|c(t) - s*|^2 - R_m^2)   [m^2],     R_m = R + r + delta,

s* the point of the link nearest c(t) (the segment parameter clamped to [0, 1]), r the
link's radius and delta a safety gap (both zero in the paper variant, which treats a
link as its axis). W_k > 0 exactly when the capsule of radius r + delta around the link
misses the disc. With r = c - s*:

    dW/dq_m = -r . perp(s* - j_m)   for the joints m <= k (j_m the joint's position,
                                      perp(x, y) = (-y, x)), 0 beyond
    dW/dp   = 0                     (W depends on the links, not the carried p)
    dW/dt   = r . c'                (at fixed q)

The nearest point's own motion drops out of the derivatives (it minimises |r|, or sits
at an end where it does not move along the link), so W is C^1; its second derivatives
jump where s* reaches a link's end, which the CBF filter's curvature term (`curvature`)
takes case by case. W does not depend on p, so the Lyapunov law's identity dV/dt =
-sum alpha_k w_k^2 + dV/dt|_q holds with the last term zero for a fixed disc.

The curvature c_h is the second derivative of tau -> W(q + tau w, t + tau) at tau = 0
(q'' = 0). With phi_j = q_1 + ... + q_j, its rate s_j = w_1 + ... + w_j and u_j =
(cos phi_j, sin phi_j), the points of the chain move as

    x_m'  =  sum_{j<m} l_j s_j perp(u_j),     x_m'' = -sum_{j<m} l_j s_j^2 u_j.

- s* inside the link (0 < s < 1): |c - s*| = |e|, e = d . nu the signed distance of c
  from the link's line, d = c - x_k and nu = perp(u_k), whose rates are nu' = -s_k u_k
  and nu'' = -s_k^2 nu. So W = 1/2 (e^2 - R_m^2) and

      e'  = d' . nu - s_k d . u_k
      e'' = d'' . nu - 2 s_k d' . u_k - s_k^2 e
      c_h = e'^2 + e e'',              d' = c' - x_k', d'' = c'' - x_k''.

- s* at an end P (x_k for s = 0, x_(k+1) for s = 1): W = 1/2 (|r|^2 - R_m^2), r = c - P,
  and c_h = |r'|^2 + r . r'', r' = c' - P', r'' = c'' - P''.

W' stays continuous where c_h jumps, so the exponential CBF row, an inequality on W''
wherever it exists, still keeps W above its floor through the switch.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numba

from controller.compiled import nearest_at, path_at, start_rates_one
from controller.obstacles.kind import (
    LINK,
    PARAMETERS,
    CircleFootprint,
    Field,
    Obstacle,
    register,
)
from controller.paths import Fixed, Path
from controller.types import Array

# The columns of a disc's row after the kind and the link: R_m [m], then the path's
# seven coefficients (`controller.compiled.path_at`).
RADIUS, PATH = PARAMETERS, PARAMETERS + 1


@numba.njit(cache=True, error_model="numpy")
def disc_value(row: Array, lengths: Array, ends: Array, t: float, gq: Array, rate: Array) -> float:
    """W of one link and one disc at time t [s] [m^2]; dW/dq into gq (n,) and dW/dt at
    fixed q into rate[0] [m^2/s] (the module docstring)."""
    n, k = lengths.shape[0], int(row[LINK])
    cx, cy, vx, vy, _, _ = path_at(row[PATH:], t)
    _, nx, ny = nearest_at(lengths, ends, k, cx, cy)
    rx, ry = cx - nx, cy - ny
    for m in range(n):
        if m > k:
            gq[m] = 0.0
            continue
        jx = 0.0 if m == 0 else ends[m - 1, 0]
        jy = 0.0 if m == 0 else ends[m - 1, 1]
        gq[m] = -(rx * -(ny - jy) + ry * (nx - jx))
    rate[0] = rx * vx + ry * vy
    return 0.5 * (rx * rx + ry * ry - row[RADIUS] * row[RADIUS])


@numba.njit(cache=True, error_model="numpy")
def disc_curvature(
    row: Array, lengths: Array, q: Array, w: Array, t: float, trig: Array, ends: Array
) -> float:
    """c_h of one link and one disc at (q, w) and time t [m^2/s^2] (the module
    docstring), trig and ends q's `angles_one` and `ends_one`."""
    k = int(row[LINK])
    cx, cy, cvx, cvy, cax, cay = path_at(row[PATH:], t)
    s, _, _ = nearest_at(lengths, ends, k, cx, cy)
    vx, vy, ax, ay, rate = start_rates_one(lengths, w, trig, k)  # x_k', x_k'' and s_k
    ux, uy, length = trig[k, 0], trig[k, 1], lengths[k]
    x0 = 0.0 if k == 0 else ends[k - 1, 0]
    y0 = 0.0 if k == 0 else ends[k - 1, 1]
    dx, dy = cx - x0, cy - y0  # d = c - x_k and its rates
    dvx, dvy = cvx - vx, cvy - vy
    dax, day = cax - ax, cay - ay
    if 0.0 < s < 1.0:
        e = -dx * uy + dy * ux
        e1 = (-dvx * uy + dvy * ux) - rate * (dx * ux + dy * uy)
        e2 = (-dax * uy + day * ux) - 2.0 * rate * (dvx * ux + dvy * uy) - rate * rate * e
        return e1 * e1 + e * e2
    if s >= 1.0:  # r = c - x_(k+1), x_(k+1) = x_k + l_k u_k
        dx, dy = dx - length * ux, dy - length * uy
        dvx, dvy = dvx + length * rate * uy, dvy - length * rate * ux
        dax, day = dax + length * rate * rate * ux, day + length * rate * rate * uy
    return dvx * dvx + dvy * dvy + dx * dax + dy * day


@register
@dataclass(frozen=True)
class Disc(Obstacle):
    """A disc obstacle, `kind = "disc"`.

    Attributes:
        name: Its key in scenario files, reports and contact records ("pillar").
        radius: R [m].
        path: Where its centre is at each time.
    """

    kind: ClassVar[str] = "disc"
    fields: ClassVar[tuple[Field, ...]] = (Field("radius", "its radius [m]", positive=True),)
    unit: ClassVar[str] = "m^2"
    value = disc_value
    curvature = disc_curvature

    name: str
    radius: float
    path: Path

    @classmethod
    def fixed(cls, name: str, centre: tuple[float, float], radius: float) -> Disc:
        """A disc that stays at `centre` [m]."""
        return cls(name, radius, Fixed(centre))

    def parameters(self, margin: float) -> tuple[float, ...]:
        return (self.radius + margin, *self.path.coefficients)

    def footprint(self, t: float | Array) -> CircleFootprint:
        return CircleFootprint(self.path.position(t), self.radius)

    def level(self, margin: float, clearance: float) -> float:
        """1/2 ((R_m + clearance)^2 - R_m^2) [m^2]."""
        R = self.radius + margin
        return 0.5 * ((R + clearance) ** 2 - R**2)

    def describe(self) -> str:
        return f"R = {self.radius:g} m"
