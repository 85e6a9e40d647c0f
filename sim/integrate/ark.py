"""One step of the additive Runge-Kutta pair for a batch of trajectories, each with its
own step size, and the step's dense output.

Why an additive (IMEX) method. The closed loop is stiff: w' = u = -alpha w - G(p, q) with
alpha = 100 in Scenario 2, and G itself stiffens near a wall and at a trap (its barrier
terms grow like 1 / W^3), so an explicit method is held to steps of about 3 / alpha or
less whatever the accuracy asked, for the whole 40 s. Splitting, over each step from x_n,

    x' = f_I(x) + f_E(x),   f_I(x) = M (x - x_n),   f_E(x) = x' - f_I(x),

with M the loop's Jacobian in simplified form (`Split`: the damping, q' = w, p' = J w
and the curvature of G, frozen at x_n), the stiff linear part is taken implicitly and
the rest explicitly by Kennedy & Carpenter's ARK3(2)4L[2]SA (Appl. Numer. Math. 44 (2003)
139-181; `sim.integrate.tableau`). M is block triangular, so an implicit stage costs one
2 x 2 solve per trajectory, and the curvature two extra evaluations per step. f_E is the
full right-hand side (the control law of `controller`) minus f_I, so the split changes
nothing of the system, only which part the method treats implicitly; any M keeps the
method's order. Measured against the LSODA reference (rtol 1e-10) this was, per
trajectory, the fastest of the methods tried at matching outcomes (explicit
Dormand-Prince 5(4): stability-bound steps; one stacked solve_ivp BDF with a
block-diagonal jac_sparsity: one step size for all): `sim.bench.maps.bench_sweep`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from controller import LyapunovController, end_effector_jacobian
from sim.common import Array, BoolArray
from sim.integrate.curvature import curvature, eigen
from sim.integrate.options import BatchOptions
from sim.integrate.rhs import Eval, evaluate, min_W
from sim.integrate.tableau import Tableau


class Step(NamedTuple):
    """One step attempt of each trajectory.

    Attributes:
        x1: The state at the end of the step (n, 6).
        error: Scaled RMS error per trajectory; inf where the step is invalid (n,).
        crossed: Some W_i <= 0 at a stage or at x1 (n,).
        end: The loop at x1.
    """

    x1: Array
    error: Array
    crossed: BoolArray
    end: Eval


class Split:
    """The implicit part f_I(x) = M (x - x_n) of the loop over one step from x_n.

    M is the loop's Jacobian without what makes it awkward, frozen at x_n:

        M (dp, dq, dw) = (J_n dw,  dw,  -alpha dw - H_n dq),

    with J_n = J(p_n, q_n) of system (4) and H_n the stiffness of G along the motion,
    H = dG/dp J + dG/dq (p' = J w moves p with q), by forward differences, its
    symmetric part with negative curvature dropped (a saddle's unstable direction is
    not stiff and is better taken explicitly). Any M gives an additive method its order;
    M only decides what is damped implicitly. (I - c M) Y = R solves by substitution and
    one 2 x 2 system per trajectory: ((1 + c alpha) I + c^2 H) Y_w = R_w - c H R_q, then
    Y_q = R_q + c Y_w and Y_p = R_p + c J_n Y_w.
    """

    def __init__(self, controller: LyapunovController, x0: Array, G0: Array, alpha: Array) -> None:
        p, q = x0[:, 0:2], x0[:, 2:4]
        self.J = end_effector_jacobian(controller.geometry, p, q)
        self.alpha = alpha
        self.H = _stiffness(controller, p, q, self.J, G0)

    def apply(self, Y: Array) -> Array:
        """M Y (n, 6) for Y = x - x_n."""
        dq, dw = Y[:, 2:4], Y[:, 4:6]
        dp_dot = (self.J * dw[:, None, :]).sum(axis=-1)
        dw_dot = -self.alpha * dw - (self.H * dq[:, None, :]).sum(axis=-1)
        return np.concatenate((dp_dot, dw, dw_dot), axis=1)

    def solve(self, R: Array, c: Array) -> Array:
        """Y with (I - c M) Y = R, for per-trajectory c (n, 1) [s]."""
        rp, rq, rw = R[:, 0:2], R[:, 2:4], R[:, 4:6]
        A = (c * c)[:, :, None] * self.H
        A[:, 0, 0] += 1.0 + c[:, 0] * self.alpha[0]
        A[:, 1, 1] += 1.0 + c[:, 0] * self.alpha[1]
        b = rw - c * (self.H * rq[:, None, :]).sum(axis=-1)
        det = A[:, 0, 0] * A[:, 1, 1] - A[:, 0, 1] * A[:, 1, 0]
        w0 = (A[:, 1, 1] * b[:, 0] - A[:, 0, 1] * b[:, 1]) / det
        w1 = (A[:, 0, 0] * b[:, 1] - A[:, 1, 0] * b[:, 0]) / det
        dw = np.stack((w0, w1), axis=1)
        dp = rp + c * (self.J * dw[:, None, :]).sum(axis=-1)
        return np.concatenate((dp, rq + c * dw, dw), axis=1)


def _stiffness(controller: LyapunovController, p: Array, q: Array, J: Array, G0: Array) -> Array:
    """`curvature` with negative curvature dropped, 0 where unknown (n, 2, 2)."""
    lam, v, u = eigen(curvature(controller, p, q, J, G0))
    lam = np.maximum(lam, 0.0)
    H = lam[:, 0, None, None] * v[:, :, None] * v[:, None, :]
    H += lam[:, 1, None, None] * u[:, :, None] * u[:, None, :]
    return np.where(np.isfinite(H), H, 0.0)


def step(
    controller: LyapunovController,
    tableau: Tableau,
    alpha: Array,
    x0: Array,
    f0: Array,
    G0: Array,
    h: Array,
    options: BatchOptions,
) -> Step:
    """One step of the pair from x0 (n, 6) with per-trajectory steps h (n,) [s].

    Args:
        controller: The control law.
        tableau: The additive pair.
        alpha: The damping gains (alpha1, alpha2) [1/s].
        x0: States at the start of the step (n, 6).
        f0: x' at x0 (n, 6).
        G0: G at x0 (n, 2) [rad/s^2].
        h: Step sizes (n,) [s].
        options: The tolerances of the error estimate.

    Returns:
        The end states, their scaled errors, whether a stage left D(V), the loop at x1.
    """
    hh = h[:, None]
    split = Split(controller, x0, G0, alpha)
    stage_f = [f0]  # x' at each stage
    stage_I = [np.zeros_like(x0)]  # f_I at each stage; f_I(x_n) = 0
    crossed = np.zeros(len(h), dtype=bool)
    s = tableau.stages
    for i in range(1, s):
        R = np.zeros_like(x0)
        for j in range(i):
            aE, aI = tableau.AE[i, j], tableau.AI[i, j]
            if aE != 0.0:
                R += (hh * aE) * (stage_f[j] - stage_I[j])
            if aI != 0.0:
                R += (hh * aI) * stage_I[j]
        Y = split.solve(R, hh * tableau.AI[i, i])
        ev = evaluate(controller, x0 + Y)
        crossed |= ~(min_W(ev.W) > 0.0)
        stage_f.append(ev.xdot)
        stage_I.append(split.apply(Y))
    x1 = x0.copy()
    x1_hat = x0.copy()
    for j in range(s):
        x1 += (hh * tableau.b[j]) * stage_f[j]
        x1_hat += (hh * tableau.b_hat[j]) * stage_f[j]
    end = evaluate(controller, x1)
    # The barrier terms make x' undefined beyond W = 0: a stage there is no estimate of
    # anything, so such a step is rejected whatever its error says.
    crossed |= ~(min_W(end.W) > 0.0)
    valid = ~crossed & np.all(np.isfinite(end.xdot), axis=1)
    difference = x1 - x1_hat
    scale = options.atol + options.rtol * np.maximum(np.abs(x0), np.abs(x1))
    # An error dw in a rate is damped away at the rate alpha and so moves the joint by
    # about dw / alpha: the rates are held to alpha times the tolerance of the angles.
    scale[:, 4:6] *= np.maximum(alpha, 1.0)
    with np.errstate(invalid="ignore", over="ignore"):
        error = np.sqrt(np.mean((difference / scale) ** 2, axis=1))
    error = np.where(valid & np.isfinite(error), error, np.inf)
    return Step(x1, error, crossed, end)


def hermite(x0: Array, f0: Array, x1: Array, f1: Array, h: Array, s: Array) -> Array:
    """Cubic Hermite interpolant on a step, at fractions s in [0, 1] of it (n, 6).

    Args:
        x0: States at the start of the step (n, 6).
        f0: x' at x0 (n, 6).
        x1: States at its end (n, 6).
        f1: x' at x1 (n, 6).
        h: Step sizes (n,) [s].
        s: Fractions of the step (n,).

    Returns:
        The interpolated states (n, 6).
    """
    s = s[:, None]
    hh = h[:, None]
    h00 = (1 + 2 * s) * (1 - s) ** 2
    h10 = s * (1 - s) ** 2
    h01 = s * s * (3 - 2 * s)
    h11 = s * s * (s - 1)
    return h00 * x0 + h10 * hh * f0 + h01 * x1 + h11 * hh * f1
