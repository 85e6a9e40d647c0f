"""How a kinematic run ended, judged from its end state, compiled: `judge_one` inside
the integrator, `judge` on rows of states from Python, `kinematic_end` for one run.

The outcomes are the project's one vocabulary (`sim.outcome`), as indices into
`sim.outcome.OUTCOMES` so that a batch keeps them in an int8 array. A kinematic run has
these, from its state at t_final:

- reached: within `reach_tolerance` of the target, slow, and settling there;
- trapped: at rest elsewhere: by a local minimum of the potential that is not the target;
- moving: neither;
- crossed: some W_i fell below `sim.integrate.kinematic.DOMAIN_EDGE` (the run stops there);
- failed: the step size fell below `h_min` or the run took more than `max_steps` steps.

A run's end is judged from its last state. It is slow when |w_j| < rest_speed for every
joint. Slow is not yet stopped: the overdamped loop creeps at w = -G / alpha with u
close to 0 (so neither small w nor small u proves rest), and Scenario 1 is still 0.023 m
from its target at t = 40 s with |w| < 5e-4. So the curvature H = dG/dq along the motion
(the potential's Hessian in the joint angles, by forward differences:
`sim.integrate.hessian`) and the Newton step dq = H^-1 G to the critical point nearby
say where a slow state is heading: `reached` if it is within the tolerance, slow, H is
positive definite and the point it settles at, p - J dq, is within the tolerance too;
`trapped` if it is outside, slow, H positive definite and |dq| < rest_angle (it has
stopped by a local minimum that is not the target); `moving` otherwise, which includes a
slow state by a saddle (H indefinite): it is leaving, however slowly.

A redundant arm (n > 2) moves its end-effector with two of its n joint directions. At the
target F = 0, so V = 0 along the whole self-motion manifold through it: every posture
there is a minimum, H is only semi-definite, and the sign of its curvature along the
manifold is rounding (forward differences scaled by 1 + S). So for n > 2 `reached` asks
no curvature, only that the state is within the tolerance, slow and settles within it;
`trapped` asks for no direction of descent (every eigenvalue of H above
-`sim.outcome.FLAT` times the largest); and the Newton step is the least-squares one
(H's pseudo-inverse, its flat directions left out).

The verdict is the project's one rule, `sim.outcome.end_state` (compiled), given near,
settles (slow, H at a minimum, and the point it settles at within the tolerance) and at
rest (slow, no descent, |dq| < rest_angle). Only slow states pay for H (n more
evaluations).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from controller import LyapunovController
from controller.compiled import angles_one, jacobian_one
from controller.laws.base import ControlLaw
from sim.choices import Array
from sim.integrate.avoidance_tape import Tape, drive, new_tape
from sim.integrate.closed_loop import Law, Scratch, law_of, scratch
from sim.integrate.hessian import curvature
from sim.integrate.imex import StepWork, step_work
from sim.integrate.jit import compiled, internal
from sim.integrate.linalg import norm, pseudo_inverse_step, solve, symmetric_eigen
from sim.integrate.options import BatchOptions, Settings
from sim.outcome import END_STATES, FLAT, EndState, end_state_compiled, judge_end
from sim.trajectory import Trajectory

WAITING = -2  # no verdict yet: an evaluation's avoidance values are asked for


@internal
def judge_one(
    law: Law,
    tape: Tape,
    row: int,
    s: Scratch,
    wk: StepWork,
    opt: Settings,
    x: Array,
    t: float,
    G: Array,
) -> int:
    """REACHED, TRAPPED or MOVING for the end state x (2 + 2n,) at time t [s], with G
    there (n,) [rad/s^2] (module docstring); WAITING when avoidance values are asked
    for. Uses wk's J, H, lam, vectors, b, dw, Z and R, none of the step's end."""
    n = G.shape[0]
    p, q = x[0:2], x[2 : 2 + n]
    tx, ty = law.gains[0], law.gains[1]
    tol = opt.reach_tolerance
    near = math.hypot(p[0] - tx, p[1] - ty) < tol
    for m in range(n):
        if not abs(x[2 + n + m]) < opt.rest_speed:  # neither settled nor at rest
            return end_state_compiled(near, False, False)
    angles_one(q, s.trig)
    jacobian_one(p, law.gains[2 + n : 2 + 2 * n], s.trig, wk.J)
    if not curvature(law, tape, row, s, x, t, G, wk.J, wk.H, wk.Z, wk.R):
        return WAITING
    symmetric_eigen(wk.H, wk.lam, wk.vectors)
    dq = wk.dw
    if n == 2:
        minimum = wk.lam[n - 1] > 0.0
        wk.b[:] = G
        solve(wk.H, wk.b, dq)  # Cramer's rule: H stays
        at_minimum = minimum
    else:  # semi-definite along the self-motions (the module docstring)
        minimum = wk.lam[n - 1] > -FLAT * abs(wk.lam[0])
        pseudo_inverse_step(wk.lam, wk.vectors, G, FLAT, dq)
        at_minimum = True
    moves_x = moves_y = 0.0  # J dq, the end-effector's way to the critical point
    for m in range(n):
        moves_x += wk.J[0, m] * dq[m]
        moves_y += wk.J[1, m] * dq[m]
    settles_x, settles_y = p[0] - moves_x, p[1] - moves_y
    settles = at_minimum and math.hypot(settles_x - tx, settles_y - ty) < tol
    return end_state_compiled(near, settles, minimum and norm(dq) < opt.rest_angle)


@compiled
def judge_rows(
    law: Law, tape: Tape, opt: Settings, X: Array, T: Array, G: Array, verdict: NDArray[np.int8]
) -> None:
    """`judge_one` of each row of X (r, 2 + 2n) at times T (r,) with G (r, n) still
    WAITING in verdict (r,), into it; row i of the tape is row i's."""
    n = G.shape[1]
    s = scratch(n, law.beta.shape[0], law.Ob.shape[0])
    wk = step_work(n, law.beta.shape[0], 1)
    for i in range(X.shape[0]):
        if verdict[i] == WAITING:
            s.used[0] = 0
            verdict[i] = judge_one(law, tape, i, s, wk, opt, X[i], T[i], G[i])


def judge(
    controller: LyapunovController,
    x: Array,
    G: Array,
    opts: BatchOptions,
    t: float | Array = 0.0,
) -> NDArray[np.int8]:
    """REACHED, TRAPPED or MOVING for end states (r, 2 + 2 n) (module docstring).

    Args:
        controller: The control law.
        x: End states (r, 2 + 2 n).
        G: The gradient term at them (r, n) [rad/s^2].
        opts: The thresholds.
        t: Their time [s], one or one per state.

    Returns:
        An index into `OUTCOMES` per state (r,).
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    G = np.ascontiguousarray(G, dtype=np.float64)
    T = np.ascontiguousarray(np.broadcast_to(np.asarray(t, np.float64), len(x)))
    law = law_of(controller)
    n, k = controller.geometry.joints, len(controller.names)
    tape = new_tape(0 if law.compiled else len(x), n, n, k)
    verdict = np.full(len(x), WAITING, dtype=np.int8)
    settings = opts.settings()
    drive(lambda: judge_rows(law, tape, settings, x, T, G, verdict), controller, tape)
    return verdict


def kinematic_end(law: ControlLaw, trajectory: Trajectory, opts: BatchOptions) -> EndState | None:
    """How a kinematic run of `law` stood at its last state: the paper's law by its
    potential's curvature (`judge`); any other law, which has no potential to judge by,
    from its distance and rates (`sim.outcome.judge_end`). None for a run that stopped
    early: its stop decides its outcome, and its last state may be beyond a wall."""
    tr = trajectory
    if tr.stop is not None:
        return None
    x = np.concatenate((tr.p[-1], tr.q[-1], tr.w[-1]))
    if isinstance(law, LyapunovController):
        G = law.evaluate(tr.p[-1:], tr.q[-1:], tr.w[-1:], float(tr.t[-1])).G
        return END_STATES[judge(law, x[None], G, opts, float(tr.t[-1]))[0]]
    distance = float(tr.distance((law.target.x, law.target.y))[-1])
    return judge_end(distance, tr.w[-1], opts.reach_tolerance, opts.rest_speed)
