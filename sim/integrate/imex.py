"""One step of the additive Runge-Kutta pair for one trajectory, compiled, and the step's
dense output.

Why an additive (IMEX) method. The closed loop is stiff: w' = u = -alpha w - G(p, q) with
alpha = 100 in Scenario 2, and G itself stiffens near a wall and at a trap (its barrier
terms grow like 1 / W^3), so an explicit method is held to steps of about 3 / alpha or
less whatever the accuracy asked, for the whole 40 s. Splitting, over each step from x_n,

    x' = f_I(x) + f_E(x),   f_I(x) = M (x - x_n),   f_E(x) = x' - f_I(x),

with M the loop's Jacobian in simplified form (the damping, q' = w, p' = J w and the
curvature of G, frozen at x_n), the stiff linear part is taken implicitly and the rest
explicitly by Kennedy & Carpenter's ARK3(2)4L[2]SA (Appl. Numer. Math. 44 (2003)
139-181; `sim.integrate.tableau`). f_E is the full right-hand side minus f_I, so the
split changes nothing of the system, only which part the method treats implicitly; any
M keeps the method's order. Why this kind of method: an explicit pair's steps would be
bound by the stiff damping (stability, not accuracy), and one stacked implicit solve of
the whole batch would give every trajectory one step size. `benchmarks.maps.bench_sweep`
measures it against the LSODA reference (rtol 1e-10): the outcomes it must match, and
the cost per start.

The split. M is the loop's Jacobian without what makes it awkward, frozen at x_n:

    M (dp, dq, dw) = (J_n dw,  dw,  -alpha dw - H_n dq),

with J_n = J(p_n, q_n) of system (4) and H_n the stiffness of G along the motion
(`sim.integrate.hessian`: its curvature, negative curvature dropped). M is block
triangular, so (I - c M) Y = R solves by substitution and one n x n system:
((1 + c alpha) I + c^2 H) Y_w = R_w - c H R_q, then Y_q = R_q + c Y_w and
Y_p = R_p + c J_n Y_w; the curvature costs n extra evaluations a step.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from controller.compiled import angles_one, jacobian_one
from sim.choices import Array
from sim.integrate.avoidance_tape import Tape
from sim.integrate.closed_loop import Law, Scratch, all_positive, closed_loop
from sim.integrate.hessian import curvature, stiffness
from sim.integrate.jit import inlined, internal
from sim.integrate.linalg import solve
from sim.integrate.options import Settings
from sim.integrate.tableau import Tableau


class StepWork(NamedTuple):
    """Work space of one trajectory's steps (n joints, m = 2 + 2n, k functions, s
    stages), and the end of the last attempt: x1, x'(x1), W, G and V there.

    Attributes:
        J: J_n (2, n); the judge's J too.
        H: H_n (n, n); the judge's H too.
        lam: Eigenvalues (n,).
        vectors: Eigenvectors (n, n).
        A: The implicit stage's matrix (n, n).
        b: Its right-hand side (n,).
        dw: Its solution (n,); the judge's Newton step too.
        F: x' at each stage (s, m).
        FI: f_I at each stage (s, m).
        R: A stage's right-hand side (m,).
        Y: Its x - x_n (m,).
        Z: The stage's state (m,); the curvature's points too.
        x1: The end of the step (m,).
        x1_hat: The embedded solution (m,).
        f1: x' at x1 (m,).
        W1: W at x1 (k,).
        G1: G at x1 (n,).
        V1: V at x1 (1,).
    """

    J: Array
    H: Array
    lam: Array
    vectors: Array
    A: Array
    b: Array
    dw: Array
    F: Array
    FI: Array
    R: Array
    Y: Array
    Z: Array
    x1: Array
    x1_hat: Array
    f1: Array
    W1: Array
    G1: Array
    V1: Array


@internal
def step_work(n: int, k: int, stages: int) -> StepWork:
    """A `StepWork` for an arm of n joints, k avoidance functions and a pair of s stages."""
    m = 2 + 2 * n
    return StepWork(
        np.empty((2, n)),
        np.empty((n, n)),
        np.empty(n),
        np.empty((n, n)),
        np.empty((n, n)),
        np.empty(n),
        np.empty(n),
        np.empty((stages, m)),
        np.empty((stages, m)),
        np.empty(m),
        np.empty(m),
        np.empty(m),
        np.empty(m),
        np.empty(m),
        np.empty(m),
        np.empty(k),
        np.empty(n),
        np.empty(1),
    )


@inlined
def _split_solve(wk: StepWork, alpha: Array, R: Array, c: float, Y: Array) -> None:
    """Y with (I - c M) Y = R (module docstring), for c = h a_ii [s]."""
    n = alpha.shape[0]
    A, b, dw, H, J = wk.A, wk.b, wk.dw, wk.H, wk.J
    for a in range(n):
        total = 0.0
        for j in range(n):
            A[a, j] = (c * c) * H[a, j]
            total += H[a, j] * R[2 + j]
        A[a, a] += 1.0 + c * alpha[a]
        b[a] = R[2 + n + a] - c * total
    solve(A, b, dw)
    for i in range(2):
        total = 0.0
        for j in range(n):
            total += J[i, j] * dw[j]
        Y[i] = R[i] + c * total
    for j in range(n):
        Y[2 + j] = R[2 + j] + c * dw[j]
        Y[2 + n + j] = dw[j]


@inlined
def _split_apply(wk: StepWork, alpha: Array, Y: Array, out: Array) -> None:
    """out = M Y (m,) for Y = x - x_n."""
    n = alpha.shape[0]
    H, J = wk.H, wk.J
    for i in range(2):
        total = 0.0
        for j in range(n):
            total += J[i, j] * Y[2 + n + j]
        out[i] = total
    for a in range(n):
        total = 0.0
        for j in range(n):
            total += H[a, j] * Y[2 + j]
        out[2 + a] = Y[2 + n + a]
        out[2 + n + a] = -alpha[a] * Y[2 + n + a] - total


@inlined
def attempt(
    law: Law,
    tape: Tape,
    row: int,
    s: Scratch,
    wk: StepWork,
    pair: Tableau,
    opt: Settings,
    x0: Array,
    f0: Array,
    G0: Array,
    t0: float,
    h: float,
    t1: float,
) -> tuple[bool, float, bool]:
    """One step of the pair from x0 at t0 to t1 = t0 + h [s], into wk.x1, wk.f1, wk.W1,
    wk.G1 and wk.V1.

    The error is the scaled RMS of x1 - x1_hat, scale atol + rtol max(|x0|, |x1|); an
    error dw in a rate is damped away at the rate alpha and so moves the joint by about
    dw / alpha, so the rates are held to alpha times the tolerance of the angles. The
    barrier terms make x' undefined beyond W = 0: a stage there is no estimate of
    anything, so such a step is invalid (error inf) whatever its error says.

    Args:
        law, tape, row, s: The evaluations (`sim.integrate.closed_loop.closed_loop`).
        wk: This trajectory's work space.
        pair: The additive pair.
        opt: The tolerances.
        x0: The state at the start (m,).
        f0: x' at x0 (m,).
        G0: G at x0 (n,) [rad/s^2].
        t0: The time at the start [s].
        h: The step [s].
        t1: Its end [s] (t_final on the last step, not a sum of rounded steps).

    Returns:
        Whether it ran to its end (False: an evaluation's avoidance values are asked
        for), the scaled error, and whether some W_i <= 0 at a stage or at x1.
    """
    n, m = G0.shape[0], x0.shape[0]
    alpha = law.gains[2 : 2 + n]
    # Each array read once: in numba every read of a member takes a reference.
    F, FI, R, Y, Z, x1, x1_hat, f1 = wk.F, wk.FI, wk.R, wk.Y, wk.Z, wk.x1, wk.x1_hat, wk.f1
    AE, AI, b, b_hat, c = pair.AE, pair.AI, pair.b, pair.b_hat, pair.c
    angles_one(x0[2 : 2 + n], s.trig)
    jacobian_one(x0[0:2], law.gains[2 + n : 2 + 2 * n], s.trig, wk.J)
    if not curvature(law, tape, row, s, x0, t0, G0, wk.J, wk.H, Z, x1):
        return False, np.inf, False
    stiffness(wk.H, wk.lam, wk.vectors)
    crossed = False
    F[0] = f0
    FI[0] = 0.0  # f_I(x_n) = 0
    for i in range(1, b.shape[0]):
        R[:] = 0.0
        for j in range(i):
            aE, aI = AE[i, j], AI[i, j]
            for e in range(m):
                if aE != 0.0:
                    R[e] += (h * aE) * (F[j, e] - FI[j, e])
                if aI != 0.0:
                    R[e] += (h * aI) * FI[j, e]
        _split_solve(wk, alpha, R, h * AI[i, i], Y)
        for e in range(m):
            Z[e] = x0[e] + Y[e]
        if not closed_loop(law, tape, row, s, Z, t0 + c[i] * h, F[i]):
            return False, np.inf, False
        crossed = crossed or not all_positive(s.W)
        _split_apply(wk, alpha, Y, FI[i])
    x1[:] = x0
    x1_hat[:] = x0
    for j in range(b.shape[0]):
        for e in range(m):
            x1[e] += (h * b[j]) * F[j, e]
            x1_hat[e] += (h * b_hat[j]) * F[j, e]
    if not closed_loop(law, tape, row, s, x1, t1, f1):
        return False, np.inf, False
    wk.W1[:] = s.W
    wk.G1[:] = s.out[n:]
    wk.V1[0] = s.V[0]
    crossed = crossed or not all_positive(wk.W1)
    total = 0.0
    finite = True
    for e in range(m):
        scale = opt.atol + opt.rtol * max(abs(x0[e]), abs(x1[e]))
        if e >= 2 + n:  # the rates, the state's last n
            scale *= max(alpha[e - 2 - n], 1.0)
        total += ((x1[e] - x1_hat[e]) / scale) ** 2
        finite = finite and np.isfinite(f1[e])
    error = math.sqrt(total / m)
    if crossed or not (finite and np.isfinite(error)):
        error = np.inf
    return True, error, crossed


@inlined
def hermite(x0: Array, f0: Array, x1: Array, f1: Array, h: float, s: float, out: Array) -> None:
    """Cubic Hermite interpolant on a step of h [s], at the fraction s in [0, 1] of it,
    into out, from the states x0, x1 (m,) at its ends and their rates f0, f1: the first
    len(out) components of the state."""
    h00 = (1 + 2 * s) * (1 - s) ** 2
    h10 = s * (1 - s) ** 2
    h01 = s * s * (3 - 2 * s)
    h11 = s * s * (s - 1)
    for e in range(out.shape[0]):
        out[e] = h00 * x0[e] + h10 * h * f0[e] + h01 * x1[e] + h11 * h * f1[e]
