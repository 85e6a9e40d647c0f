"""A user's avoidance functions for the compiled integrator: their values at the points
it asks for, evaluated by their own NumPy code between its calls.

The compiled integrator (`sim.integrate.batch_loop`) evaluates the compiled avoidance
functions itself. A user's own (a subclass of `AvoidanceFunction`) only NumPy can
evaluate, so then each trajectory runs until it needs W, dW/dp and dW/dq at a point it
has no values for, writes the point (p, q, t) to `Tape.asked` and stops. `fill`
evaluates the functions at every trajectory's asked point in one call and appends the
values to that trajectory's tape; the next call runs each trajectory's unit of work
(its start, or one step with its judging) again from its beginning, reading its values
from the tape in the order it asks for them, up to the next point it lacks. A unit
commits its results only once it has run to its end, and then empties its tape, so
running it again from the same state with more of its values is the same computation:
the numbers are those the functions would give called inside it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from controller import LyapunovController
from sim.choices import Array, BoolArray


class Tape(NamedTuple):
    """The avoidance values of r trajectories' current units of work (k functions, an
    arm of n joints, at most e evaluations a unit); no rows when every function is
    compiled.

    Attributes:
        W: Values, in the order the unit asked for them (r, e, k).
        GP: dW/dp (r, e, k, 2).
        GQ: dW/dq (r, e, k, n).
        have: Evaluations on each trajectory's tape (r,).
        asked: The point each waiting trajectory asks for: (p (2) [m], q (n) [rad],
            t [s]) (r, 3 + n).
        waiting: Whether it waits for the point it asked for (r,).
    """

    W: Array
    GP: Array
    GQ: Array
    have: NDArray[np.int64]
    asked: Array
    waiting: BoolArray


def new_tape(rows: int, evaluations: int, joints: int, functions: int) -> Tape:
    """An empty tape of `rows` trajectories, each holding `evaluations` evaluations of
    `functions` avoidance functions of an arm of `joints` joints."""
    shape = (rows, evaluations, functions)
    return Tape(
        W=np.zeros(shape),
        GP=np.zeros((*shape, 2)),
        GQ=np.zeros((*shape, joints)),
        have=np.zeros(rows, dtype=np.int64),
        asked=np.zeros((rows, 3 + joints)),
        waiting=np.zeros(rows, dtype=bool),
    )


def fill(controller: LyapunovController, tape: Tape) -> None:
    """Evaluate the avoidance functions at every waiting trajectory's asked point, in
    one call, and append the values to its tape.

    Beyond a wall the values may be NaN or infinite; the integrator tests for it, so
    NumPy's warnings are silenced as the compiled evaluation has none.
    """
    rows = np.flatnonzero(tape.waiting)
    n = tape.GQ.shape[-1]
    point = tape.asked[rows]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        value = controller.avoidance(point[:, 0:2], point[:, 2 : 2 + n], point[:, 2 + n])
    slot = tape.have[rows]
    tape.W[rows, slot] = value.value
    tape.GP[rows, slot] = value.grad_p
    tape.GQ[rows, slot] = value.grad_q
    tape.have[rows] += 1
    tape.waiting[rows] = False


def drive(run: Callable[[], object], controller: LyapunovController, tape: Tape) -> None:
    """Call `run` (compiled work on the tape's trajectories) until none waits for values:
    once when the functions are compiled (a tape without rows)."""
    run()
    while tape.waiting.any():
        fill(controller, tape)
        run()
