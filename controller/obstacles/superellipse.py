"""The superellipse a box's avoidance function keeps (`controller.obstacles.box`): its
gauge G and the point of a segment where G is least, compiled.

In the box's frame, a point (X, Y) and the box's half-sizes plus a margin A, B give

    G(X, Y) = u^8 + v^8 + u^2 + v^2,     u = X / A, v = Y / B,

whose level G = 4 passes through the corners (u, v) = (1, 1) and crosses a face's axis
at u = `FACE_LEVEL`. Along a segment, in these units u(s) = u_0 + s du and v(s) = v_0 +
s dv for s in [0, 1], phi(s) = G is strongly convex (the quadratic part adds at least
2 (du^2 + dv^2) to phi''), so its minimiser s* is unique: s* = 0 if phi'(0) >= 0,
s* = 1 if phi'(1) <= 0, else the root in (0, 1) of

    phi'    = du (8 u^7 + 2 u) + dv (8 v^7 + 2 v),
    phi''   = du^2 (56 u^6 + 2) + dv^2 (56 v^6 + 2),
    phi'''  = 336 (du^3 u^5 + dv^3 v^5),
    phi'''' = 1680 (du^4 u^4 + dv^4 v^4),

found by Halley's method in a bracket (`nearest`): cubically convergent, its step
f / (phi'' - f phi''' / (2 phi'')), f = phi', costs a few products more than Newton's
and, from the starts below, mostly one step where Newton's takes two.

Where the search starts. The quadratic part u^2 + v^2 is least at s_q = -(u_0 du +
v_0 dv) / (du^2 + dv^2), the octic part u^8 + v^8 at s_o, where du u^7 = -dv v^7: with
a = du^(1/7) and b = dv^(1/7) (real seventh roots, signs kept), a u = -b v, so

    s_o = -(a u_0 + b v_0) / (a du + b dv),    a du + b dv = |du|^(8/7) + |dv|^(8/7) > 0.

Both parts' slopes increase along the segment; phi'(s_q) is the octic part's slope
there and phi'(s_o) the quadratic part's, so the two have opposite signs and s* lies
between s_q and s_o: the search's first bracket. It starts at the one of the two whose
part of G dominates at s_q (`_start`): s_o for a link passing the box at a distance
(most rows of a map), s_q for one through it or beside a face and parallel to it.
"""

from __future__ import annotations

import math

import numba
import numpy as np

# The root of u^8 + u^2 = 4: where the level G = 4 crosses a face's axis, in units of
# the half-size plus the margin.
FACE_LEVEL = 1.1330408932882954

# The search's iterations for s*: 60 at most (bisection alone would reach 2^-60 of the link).
# They stop once phi'(s) is within its rounding error (EPSILON the unit roundoff's double)
# of 0, the bracket is below STEP_TOLERANCE (about 9 ulp of s in [0, 1]), or at a step
# whose own error is below STEP_TOLERANCE (`_settled`).
MAX_ITERATIONS = 60
STEP_TOLERANCE = 1e-15
EPSILON = float(np.finfo(np.float64).eps)
SEVENTH = 1.0 / 7.0


@numba.njit(cache=True, error_model="numpy")
def gauge(u: float, v: float) -> tuple[float, float, float]:
    """G at (u, v) = (X / A, Y / B) and its gradient in u and v: (G, G_u, G_v)."""
    u2, v2 = u * u, v * v
    u6, v6 = u2 * u2 * u2, v2 * v2 * v2
    return u6 * u2 + v6 * v2 + u2 + v2, (8.0 * u6 + 2.0) * u, (8.0 * v6 + 2.0) * v


@numba.njit(cache=True, error_model="numpy")
def shape(X: float, Y: float, A: float, B: float) -> tuple[float, float, float, float, float]:
    """G at the box-frame point (X, Y) [m], its gradient [1/m] and the diagonal of its
    Hessian [1/m^2] (the module docstring): (G, G_X, G_Y, G_XX, G_YY)."""
    u, v = X / A, Y / B
    G, gu, gv = gauge(u, v)
    u6, v6 = (u * u) * (u * u) * (u * u), (v * v) * (v * v) * (v * v)
    return G, gu / A, gv / B, (56.0 * u6 + 2.0) / (A * A), (56.0 * v6 + 2.0) / (B * B)


@numba.njit(cache=True, error_model="numpy")
def _first(u0: float, v0: float, du: float, dv: float, s: float) -> float:
    """phi'(s) (the module docstring)."""
    u, v = u0 + s * du, v0 + s * dv
    u2, v2 = u * u, v * v
    u6, v6 = u2 * u2 * u2, v2 * v2 * v2
    return (8.0 * u6 + 2.0) * u * du + (8.0 * v6 + 2.0) * v * dv


@numba.njit(cache=True, error_model="numpy")
def _slope(
    u0: float, v0: float, du: float, dv: float, s: float
) -> tuple[float, float, float, float, float, float]:
    """phi'(s), phi''(s), phi'''(s), u(s), v(s) and a bound on the rounding error of
    phi'(s): that of its two terms and of u and v (whose error eps |u_0| moves u's term
    by (56 u^6 + 2) |du| eps |u_0|)."""
    u, v = u0 + s * du, v0 + s * dv
    u2, v2 = u * u, v * v
    u4, v4 = u2 * u2, v2 * v2
    u6, v6 = u4 * u2, v4 * v2
    hu, hv = 56.0 * u6 + 2.0, 56.0 * v6 + 2.0
    fu, fv = (8.0 * u6 + 2.0) * u * du, (8.0 * v6 + 2.0) * v * dv
    third = 336.0 * (u4 * u * du * du * du + v4 * v * dv * dv * dv)
    noise = abs(fu) + abs(fv) + hu * abs(du) * (abs(u0) + abs(u))
    noise += hv * abs(dv) * (abs(v0) + abs(v))
    return fu + fv, hu * du * du + hv * dv * dv, third, u, v, 4.0 * EPSILON * noise


@numba.njit(cache=True, error_model="numpy")
def _settled(u: float, v: float, du: float, dv: float, fp: float, h: float) -> bool:
    """Whether a step h of Halley's method from the point (u, v), where phi'' = fp,
    leaves an error below `STEP_TOLERANCE`.

    The error after a step from s_k is K e_k^3 to leading order (e_k = s_k - s*), with
    K = phi'''^2 / (4 phi''^2) - phi'''' / (6 phi''). Once the iterates converge (each
    error at most half the one before), |e_k| is at most 2 |h|. Between s_k and s* the
    sizes of phi''' and phi'''' are at most their terms' at |u| + 2 |h du| and
    |v| + 2 |h dv|, and twice the bound on |K| they give covers the higher orders."""
    reach = 2.0 * abs(h)
    U, V = abs(u) + reach * abs(du), abs(v) + reach * abs(dv)
    U4, V4 = (U * U) * (U * U), (V * V) * (V * V)
    a3, b3 = abs(du * du * du), abs(dv * dv * dv)
    third = 336.0 * (U4 * U * a3 + V4 * V * b3)
    fourth = 1680.0 * (U4 * a3 * abs(du) + V4 * b3 * abs(dv))
    # 2 |K| reach^3 <= STEP_TOLERANCE, times phi''^2 (no division).
    bound = (0.5 * third * third + fourth * fp / 3.0) * reach * reach * reach
    return bound <= STEP_TOLERANCE * fp * fp


@numba.njit(cache=True, error_model="numpy")
def _octic_start(u0: float, v0: float, du: float, dv: float) -> float:
    """s_o, where the octic part's slope vanishes (the module docstring), from the
    seventh root of the smaller of |du|, |dv| over the larger (never a division by 0)."""
    if abs(du) >= abs(dv):
        r = math.copysign(math.pow(abs(dv / du), SEVENTH), du * dv)
        return -(u0 + r * v0) / (du + r * dv)
    r = math.copysign(math.pow(abs(du / dv), SEVENTH), du * dv)
    return -(r * u0 + v0) / (r * du + dv)


@numba.njit(cache=True, error_model="numpy", inline="always")
def _start(u0: float, v0: float, du: float, dv: float, sq: float, so: float) -> float:
    """Where the search starts (the module docstring): s_o where the octic part
    outweighs the quadratic one at s_q both in value (u^2 + v^2 > 2 there, so
    u^8 + v^8 >= (u^2 + v^2)^4 / 8 is the larger) and in its curvature along the link,
    s_q where it outweighs it in neither, else the one of the two whose Newton step
    |phi'| / phi'' is the shorter (a link beside a face and nearly parallel to it, where
    the octic part is large and nearly flat along the link)."""
    u, v = u0 + sq * du, v0 + sq * dv
    u2, v2 = u * u, v * v
    in_value = u2 + v2 > 2.0
    in_curvature = 28.0 * (du * du * u2 * u2 * u2 + dv * dv * v2 * v2 * v2) > du * du + dv * dv
    if in_value and in_curvature:
        return so
    if not in_value and not in_curvature:
        return sq
    fq, fpq, _, _, _, _ = _slope(u0, v0, du, dv, sq)
    fo, fpo, _, _, _, _ = _slope(u0, v0, du, dv, so)
    return sq if abs(fq) * fpo <= abs(fo) * fpq else so


@numba.njit(cache=True, error_model="numpy", inline="always")
def nearest(u0: float, v0: float, du: float, dv: float) -> float:
    """s*, the minimiser of phi(s) = G(u_0 + s du, v_0 + s dv) over [0, 1] (the module
    docstring).

    Inside, Halley's method on phi' (increasing) starts at s_q or s_o (`_start`) in
    their bracket and keeps the bracket of the root. Where Halley's step is not less than
    twice Newton's in the same direction (f phi''' >= phi''^2, far from the root) it
    takes Newton's, and it bisects where a step would leave the bracket or is not at
    most half the step before (the iterates crawl where the u^8 terms dominate far from
    the root). It stops at a Halley step whose own error is below `STEP_TOLERANCE`
    (`_settled`), once phi' is within its rounding error of 0 (far from the box that
    floor lies above the step tolerance), once the bracket is below `STEP_TOLERANCE`, or
    after `MAX_ITERATIONS`, returning the iterate of smallest |phi'| it has seen. The
    same pose gives the same s* every time. Inlined where it is called: as a call, its
    arguments and return cost a box's row more than its search.

    Args:
        u0, v0: The segment's start in the box's frame, over A and B.
        du, dv: Its direction x_(k+1) - x_k in the box's frame, over A and B.
    """
    if _first(u0, v0, du, dv, 0.0) >= 0.0:
        return 0.0
    if _first(u0, v0, du, dv, 1.0) <= 0.0:
        return 1.0
    quadratic = -(u0 * du + v0 * dv) / (du * du + dv * dv)
    octic = _octic_start(u0, v0, du, dv)
    lo, hi = max(0.0, min(quadratic, octic)), min(1.0, max(quadratic, octic))
    if hi <= lo:  # both starts rounded past the same end, s* at it to rounding
        return min(max(hi, 0.0), 1.0)
    s = _start(u0, v0, du, dv, min(max(quadratic, lo), hi), min(max(octic, lo), hi))
    f, fp, third, u, v, noise = _slope(u0, v0, du, dv, s)
    best, least, last = s, math.inf, hi - lo
    for _ in range(MAX_ITERATIONS):
        if abs(f) < least:
            best, least = s, abs(f)
        if abs(f) <= noise:
            break
        if f < 0.0:
            lo = s
        else:
            hi = s
        # Halley's step f / (phi'' - f phi''' / (2 phi'')), or Newton's f / phi''.
        den = 2.0 * fp * fp - f * third
        halley = den > fp * fp
        step = 2.0 * f * fp / den if halley else f / fp
        new = s - step
        if halley and lo <= new <= hi and _settled(u, v, du, dv, fp, step):
            return new
        if not lo < new < hi or abs(step) > 0.5 * abs(last):
            new = 0.5 * (lo + hi)
        last, s = new - s, new
        if hi - lo <= STEP_TOLERANCE:
            break
        f, fp, third, u, v, noise = _slope(u0, v0, du, dv, s)
    return best


@numba.njit(cache=True, error_model="numpy")
def eighth_root(x: float) -> float:
    """x^(1/8) for x >= 0, by three square roots (a tenth of pow's time)."""
    return math.sqrt(math.sqrt(math.sqrt(x)))


@numba.njit(cache=True, error_model="numpy")
def gauge_rows(X: np.ndarray, Y: np.ndarray, A: float, B: float, G: np.ndarray) -> None:
    """`shape`'s G at box-frame points X, Y (r,) [m] into G (r,)."""
    for i in range(X.shape[0]):
        G[i] = shape(X[i], Y[i], A, B)[0]
