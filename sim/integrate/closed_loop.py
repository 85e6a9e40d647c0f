"""System (4) at one state, compiled: x' under u = -alpha w - G, with the W, V and G it
yields, for the compiled integrator (`sim.integrate.batch_loop`).

x = (p, q, w) of an arm of n joints (`sim.integrate.kinematic`), p' = J(p, q) w,
q' = w, w' = u, the law `controller.laws.lyapunov_compiled.law`. Its avoidance functions are the
compiled ones (`controller.obstacles.rows.avoidance_one`), or a user's, whose values come from
the trajectory's tape (`sim.integrate.avoidance_tape`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from controller import LyapunovController
from controller.compiled import angles_one, feature_count
from controller.laws.lyapunov_compiled import law as lyapunov_law
from controller.obstacles import OBSTACLE_COLUMNS, addresses
from controller.obstacles.rows import avoidance_one
from sim.choices import Array
from sim.integrate.avoidance_tape import Tape
from sim.integrate.jit import compiled, inlined, internal


class Law(NamedTuple):
    """The law as compiled code reads it (`controller.laws.base.LawTable`).

    Attributes:
        gains: (target x [m], target y [m], alpha_1..alpha_n [1/s], l_1..l_n [m]).
        beta: Control parameters (k,).
        A: Coefficients of the affine functions (ka, 4n).
        c: Their offsets (ka,).
        Ob: Rows of the obstacles' functions (ko, 16).
        kinds: The obstacle kinds' compiled functions in this process (K, 2)
            (`controller.obstacles.kind.addresses`).
        compiled: Every avoidance function is in A, c and Ob; otherwise none is, and their
            values come from a tape.
    """

    gains: Array
    beta: Array
    A: Array
    c: Array
    Ob: Array
    kinds: Array
    compiled: bool


def law_of(controller: LyapunovController) -> Law:
    """The controller's law for compiled code: its table, or for a user's avoidance
    functions its gains and betas with no compiled function."""
    table = controller.compiled_table()
    if table is not None:
        return Law(table.gains, table.beta, table.A, table.c, table.Ob, addresses(table.Ob), True)
    g, n = controller.geometry, controller.geometry.joints
    target = (controller.target.x, controller.target.y)
    gains = np.array((*target, *controller.gains.alpha, *g.lengths), dtype=np.float64)
    beta = np.array([term.beta for term in controller.terms], dtype=np.float64)
    A, c = np.zeros((0, feature_count(n))), np.zeros(0)
    none = np.zeros((0, OBSTACLE_COLUMNS))
    return Law(gains, beta, A, c, none, addresses(none), False)


class Scratch(NamedTuple):
    """Work space of one evaluation (n joints, k functions, ko of them obstacles'), and what
    it leaves: W, dW/dp, dW/dq, J, (u, G) and V at the state last evaluated.

    Attributes:
        trig: `angles_one` of q (n, 2).
        ends: The links' far ends (n, 2) [m].
        J: J(p, q) (2, n) [m/rad].
        wt: dW/dt of the obstacles' functions (ko,).
        W: Avoidance values (k,).
        gp: dW/dp (k, 2).
        gq: dW/dq (k, n).
        out: (u_1..u_n [rad/s^2], G_1..G_n) (2n,).
        V: The Lyapunov function (1,).
        used: Evaluations read from the tape in the current unit of work (1,).
    """

    trig: Array
    ends: Array
    J: Array
    wt: Array
    W: Array
    gp: Array
    gq: Array
    out: Array
    V: Array
    used: NDArray[np.int64]


@compiled
def scratch(n: int, k: int, ko: int) -> Scratch:
    """A `Scratch` for an arm of n joints and k avoidance functions, ko of them obstacles'."""
    return Scratch(
        np.empty((n, 2)),
        np.empty((n, 2)),
        np.empty((2, n)),
        np.empty(ko),
        np.empty(k),
        np.empty((k, 2)),
        np.empty((k, n)),
        np.empty(2 * n),
        np.empty(1),
        np.zeros(1, dtype=np.int64),
    )


@inlined
def avoidance(law: Law, tape: Tape, row: int, s: Scratch, p: Array, q: Array, t: float) -> bool:
    """W, dW/dp and dW/dq at (p, q) and time t [s] into s (s.trig holds q's angles):
    compiled, or the next values on tape row `row`; False when the tape has no more,
    and the point is then asked for."""
    if law.compiled:
        n = q.shape[0]
        lengths = law.gains[2 + n : 2 + 2 * n]
        A, c, Ob, kinds = law.A, law.c, law.Ob, law.kinds
        avoidance_one(A, c, Ob, kinds, lengths, p, q, t, s.trig, s.ends, s.W, s.gp, s.gq, s.wt)
        return True
    return read_tape(tape, row, s, p, q, t)


@internal
def read_tape(tape: Tape, row: int, s: Scratch, p: Array, q: Array, t: float) -> bool:
    """The next avoidance values on tape row `row` into s; False when it has no more,
    and (p, q, t) is then asked for."""
    j = s.used[0]
    if j < tape.have[row]:
        s.W[:] = tape.W[row, j]
        s.gp[:, :] = tape.GP[row, j]
        s.gq[:, :] = tape.GQ[row, j]
        s.used[0] = j + 1
        return True
    n = q.shape[0]
    tape.asked[row, 0:2] = p
    tape.asked[row, 2 : 2 + n] = q
    tape.asked[row, 2 + n] = t
    tape.waiting[row] = True
    return False


@inlined
def closed_loop(
    law: Law, tape: Tape, row: int, s: Scratch, x: Array, t: float, xdot: Array
) -> bool:
    """x' of system (4) at state x (2 + 2n,) and time t [s] into xdot, as
    `sim.integrate.kinematic.closed_loop_rhs`; W, J, (u, G) and V are left in s.

    Beyond a wall (some W_i <= 0) the barrier terms are undefined: the values there are
    NaN or infinite, for the caller to test. False, with nothing computed, when the
    avoidance values are asked for (`avoidance`).
    """
    n = (x.shape[0] - 2) // 2
    p, q, w = x[0:2], x[2 : 2 + n], x[2 + n :]
    trig, J, out = s.trig, s.J, s.out  # each read of a member costs a reference count
    angles_one(q, trig)
    if not avoidance(law, tape, row, s, p, q, t):
        return False
    s.V[0] = lyapunov_law(p, q, w, law.gains, law.beta, trig, s.W, s.gp, s.gq, J, out)
    for i in range(2):
        rate = 0.0
        for m in range(n):
            rate += J[i, m] * w[m]
        xdot[i] = rate
    for m in range(n):
        xdot[2 + m] = w[m]
        xdot[2 + n + m] = out[m]
    return True


@inlined
def all_positive(W: Array) -> bool:
    """Every W_i > 0 (True without avoidance functions; False where one is NaN)."""
    for value in W:
        if not value > 0.0:
            return False
    return True
