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
n x n solve per trajectory (n joints), and the curvature n extra evaluations per step. f_E is the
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
from sim.integrate.curvature import curvature, eigen, solve_rows
from sim.integrate.kinematic import split_state
from sim.integrate.options import BatchOptions
from sim.integrate.rhs import Eval, evaluate, min_W
from sim.integrate.tableau import Tableau


class Step(NamedTuple):
    """One step attempt of each trajectory.

    Attributes:
        x1: The state at the end of the step (r, 2 + 2 n).
        error: Scaled RMS error per trajectory; inf where the step is invalid (r,).
        crossed: Some W_i <= 0 at a stage or at x1 (r,).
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
    one n x n system per trajectory: ((1 + c alpha) I + c^2 H) Y_w = R_w - c H R_q, then
    Y_q = R_q + c Y_w and Y_p = R_p + c J_n Y_w.
    """

    def __init__(self, controller: LyapunovController, x0: Array, G0: Array, alpha: Array) -> None:
        p, q, _ = split_state(x0)
        self.J = end_effector_jacobian(controller.geometry, p, q)
        self.alpha = alpha
        self.H = _stiffness(controller, p, q, self.J, G0)

    def apply(self, Y: Array) -> Array:
        """M Y (r, 2 + 2 n) for Y = x - x_n."""
        _, dq, dw = split_state(Y)
        dp_dot = (self.J * dw[:, None, :]).sum(axis=-1)
        dw_dot = -self.alpha * dw - (self.H * dq[:, None, :]).sum(axis=-1)
        return np.concatenate((dp_dot, dw, dw_dot), axis=1)

    def solve(self, R: Array, c: Array) -> Array:
        """Y with (I - c M) Y = R, for per-trajectory c (r, 1) [s]."""
        rp, rq, rw = split_state(R)
        A = (c * c)[:, :, None] * self.H
        for k in range(len(self.alpha)):
            A[:, k, k] += 1.0 + c[:, 0] * self.alpha[k]
        b = rw - c * (self.H * rq[:, None, :]).sum(axis=-1)
        dw = solve_rows(A, b)
        dp = rp + c * (self.J * dw[:, None, :]).sum(axis=-1)
        return np.concatenate((dp, rq + c * dw, dw), axis=1)


def _stiffness(controller: LyapunovController, p: Array, q: Array, J: Array, G0: Array) -> Array:
    """`curvature` with negative curvature dropped, 0 where unknown (r, n, n):
    sum_i max(lambda_i, 0) v_i v_i^T over its eigenpairs."""
    lam, vectors = eigen(curvature(controller, p, q, J, G0))
    lam = np.maximum(lam, 0.0)
    v = vectors[:, :, 0]
    H = lam[:, 0, None, None] * v[:, :, None] * v[:, None, :]
    for i in range(1, lam.shape[1]):
        v = vectors[:, :, i]
        H += lam[:, i, None, None] * v[:, :, None] * v[:, None, :]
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
    """One step of the pair from x0 (r, 2 + 2 n) with per-trajectory steps h (r,) [s].

    Args:
        controller: The control law.
        tableau: The additive pair.
        alpha: The damping gains (alpha_1..alpha_n) [1/s].
        x0: States at the start of the step (r, 2 + 2 n).
        f0: x' at x0 (r, 2 + 2 n).
        G0: G at x0 (r, n) [rad/s^2].
        h: Step sizes (r,) [s].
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
    scale[:, -len(alpha) :] *= np.maximum(alpha, 1.0)  # the rates, the state's last n
    with np.errstate(invalid="ignore", over="ignore"):
        error = np.sqrt(np.mean((difference / scale) ** 2, axis=1))
    error = np.where(valid & np.isfinite(error), error, np.inf)
    return Step(x1, error, crossed, end)


def hermite(x0: Array, f0: Array, x1: Array, f1: Array, h: Array, s: Array) -> Array:
    """Cubic Hermite interpolant on a step, at fractions s in [0, 1] of it (r, 2 + 2 n).

    Args:
        x0: States at the start of the step (r, 2 + 2 n).
        f0: x' at x0 (r, 2 + 2 n).
        x1: States at its end (r, 2 + 2 n).
        f1: x' at x1 (r, 2 + 2 n).
        h: Step sizes (r,) [s].
        s: Fractions of the step (r,).

    Returns:
        The interpolated states (r, 2 + 2 n).
    """
    s = s[:, None]
    hh = h[:, None]
    h00 = (1 + 2 * s) * (1 - s) ** 2
    h10 = s * (1 - s) ** 2
    h01 = s * s * (3 - 2 * s)
    h11 = s * s * (s - 1)
    return h00 * x0 + h10 * hh * f0 + h01 * x1 + h11 * hh * f1
