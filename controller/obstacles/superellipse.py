"""The superellipse a box's avoidance function keeps (`controller.obstacles.box`): its
gauge G and the point of a segment where G is least, compiled.

In the box's frame, a point (X, Y) and the box's half-sizes plus a margin A, B give

    G(X, Y) = u^8 + v^8 + u^2 + v^2,     u = X / A, v = Y / B,

whose level G = 4 passes through the corners (u, v) = (1, 1) and crosses a face's axis
at u = `FACE_LEVEL`. Along a segment x'_0 + s d', s in [0, 1], phi(s) = G is strongly
convex (the quadratic part adds at least 2 (d_X^2 / A^2 + d_Y^2 / B^2) to phi''), so its
minimiser s* is unique: s* = 0 if phi'(0) >= 0, s* = 1 if phi'(1) <= 0, else the root
of phi' in (0, 1), by Newton's method in a bracket, bisecting where a Newton step leaves
it or does not halve the step before (`nearest`). With

    grad G = (8 u^7 + 2 u) (1/A, 0) + (8 v^7 + 2 v) (0, 1/B)
    H      = diag((56 u^6 + 2) / A^2, (56 v^6 + 2) / B^2)
    phi'   = grad G . d',   phi'' = d'^T H d'.
"""

from __future__ import annotations

import math

import numba
import numpy as np

# The root of u^8 + u^2 = 4: where the level G = 4 crosses a face's axis, in units of
# the half-size plus the margin.
FACE_LEVEL = 1.1330408932882954

# Newton's iterations for s*: 60 at most (bisection alone would reach 2^-60 of the link);
# they stop once a step or the bracket is below STEP_TOLERANCE, about 9 ulp of s in [0, 1],
# or phi'(s) is within its rounding error (EPSILON the unit roundoff's double) of 0.
MAX_ITERATIONS = 60
STEP_TOLERANCE = 1e-15
EPSILON = float(np.finfo(np.float64).eps)


@numba.njit(cache=True, error_model="numpy")
def shape(X: float, Y: float, A: float, B: float) -> tuple[float, float, float, float, float]:
    """G at the box-frame point (X, Y) [m], its gradient [1/m] and the diagonal of its
    Hessian [1/m^2] (the module docstring): (G, G_X, G_Y, G_XX, G_YY)."""
    u, v = X / A, Y / B
    u2, v2 = u * u, v * v
    u6, v6 = u2 * u2 * u2, v2 * v2 * v2
    G = u6 * u2 + v6 * v2 + u2 + v2
    return (
        G,
        (8.0 * u6 + 2.0) * u / A,
        (8.0 * v6 + 2.0) * v / B,
        (56.0 * u6 + 2.0) / (A * A),
        (56.0 * v6 + 2.0) / (B * B),
    )


@numba.njit(cache=True, error_model="numpy")
def _slope(
    X0: float, Y0: float, dX: float, dY: float, A: float, B: float, s: float
) -> tuple[float, float, float]:
    """phi'(s) and phi''(s) of phi(s) = G(x'_0 + s d'), the link in the box's frame, and
    a bound on the rounding error of phi'(s): that of its two terms and of X and Y
    (whose error eps |X0| moves G_X by G_XX eps |X0|)."""
    X, Y = X0 + s * dX, Y0 + s * dY
    _, gX, gY, hX, hY = shape(X, Y, A, B)
    fX, fY = gX * dX, gY * dY
    noise = (
        abs(fX) + abs(fY) + hX * abs(dX) * (abs(X0) + abs(X)) + hY * abs(dY) * (abs(Y0) + abs(Y))
    )
    return fX + fY, hX * dX * dX + hY * dY * dY, 4.0 * EPSILON * noise


@numba.njit(cache=True, error_model="numpy")
def nearest(X0: float, Y0: float, dX: float, dY: float, A: float, B: float) -> float:
    """s*, the minimiser of phi(s) = G(x'_0 + s d') over [0, 1] (the module docstring).

    Inside, Newton's method on phi' (increasing) keeps a bracket [lo, hi] of its root
    and bisects where a Newton step would leave it or is not at most half the step
    before (Newton's iterates crawl where the u^8 terms dominate far from the root). It
    stops once phi' is within its rounding error of 0 (far from the box that floor lies
    above the step tolerance, and bisecting from it would only walk back to it), a step
    or the bracket is below `STEP_TOLERANCE`, or after `MAX_ITERATIONS`; it returns the
    iterate of smallest |phi'| it has seen. The same pose gives the same s* every time.

    Args:
        X0, Y0: The link's start in the box's frame [m].
        dX, dY: The link's direction x_(k+1) - x_k in the box's frame [m].
        A, B: The inflated half width and half height [m].
    """
    f, _, _ = _slope(X0, Y0, dX, dY, A, B, 0.0)
    if f >= 0.0:
        return 0.0
    f, _, _ = _slope(X0, Y0, dX, dY, A, B, 1.0)
    if f <= 0.0:
        return 1.0
    lo, hi = 0.0, 1.0
    # Start at the minimiser of the quadratic part u^2 + v^2, which dominates G inside
    # the box and near it (where s* matters most), else in the middle.
    a2, b2 = 1.0 / (A * A), 1.0 / (B * B)
    s = -(X0 * dX * a2 + Y0 * dY * b2) / (dX * dX * a2 + dY * dY * b2)
    if not lo < s < hi:
        s = 0.5
    best, least, last = s, math.inf, hi - lo
    for _ in range(MAX_ITERATIONS):
        f, fp, noise = _slope(X0, Y0, dX, dY, A, B, s)
        if abs(f) < least:
            best, least = s, abs(f)
        if abs(f) <= noise:
            break
        if f < 0.0:
            lo = s
        else:
            hi = s
        newton = f / fp
        new = s - newton
        if abs(newton) <= STEP_TOLERANCE:
            if lo <= new <= hi:  # its last step, from within a few ulp of the root
                f, _, _ = _slope(X0, Y0, dX, dY, A, B, new)
                if abs(f) < least:
                    best = new
            break
        if not lo < new < hi or abs(newton) > 0.5 * abs(last):
            new = 0.5 * (lo + hi)
        last, s = new - s, new
        if hi - lo <= STEP_TOLERANCE:
            break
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
