"""Each trajectory of a batch integrated from its start to its end by compiled code,
without Python's lock, so that threads run shares of a batch side by side
(`sim.integrate.batch`).

A trajectory's run is a sequence of units of work, each committed to its row of the
`BatchState` only once it has run to its end: its start (`_begin`: x' there, the first
step size, settling at once), then steps (`_advance`: one attempt of the pair, and when
accepted the samples on the output grid, settling and the judging of its end). With a
user's avoidance functions a unit stops where it needs values it has no tape for, and
runs again from its beginning once they are there (`sim.integrate.avoidance_tape`).

Step size: the usual 0.9 (1 / err)^(1 / (q + 1)) within [0.2, 5], no growth after a
rejection, a quarter where the step left D(V) or gave no finite estimate. A step of
h_min that still crosses W = 0 puts the state on the wall to within what the solver
can resolve: the run has left D(V) (`crossed`). Any other collapse, or more than
max_steps attempts, is a failure.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from sim.choices import Array
from sim.integrate.avoidance_tape import Tape
from sim.integrate.batch_state import RUNNING, BatchState
from sim.integrate.borrowed_views import borrowed
from sim.integrate.closed_loop import Law, Scratch, closed_loop, scratch
from sim.integrate.imex import StepWork, attempt, hermite, step_work
from sim.integrate.jit import compiled_nogil, inlined, internal
from sim.integrate.judge import WAITING, judge_one
from sim.integrate.kinematic import DOMAIN_EDGE
from sim.integrate.options import Settings
from sim.integrate.tableau import Tableau
from sim.outcome import CROSSED, FAILED, REACHED

# Neighbouring trajectories run on one thread, the groups interleaved between threads:
# starts next to each other cost alike, so each thread gets its share of the dear ones,
# and no two threads write to the same cache line of the batch's rows.
GROUP = 8


def evaluations_per_unit(joints: int, stages: int) -> int:
    """The most avoidance evaluations a unit of work makes, its tape's length: a step's
    n for the curvature, one at each later stage and one at its end, and n to judge its
    end (a start's: one, and n)."""
    return 2 * joints + stages


@internal
def _begin(
    law: Law, tape: Tape, row: int, s: Scratch, wk: StepWork, opt: Settings, st: BatchState, i: int
) -> bool:
    """Trajectory i's start at t = 0: x', G, V and W there, its first grid sample, its
    first step and, when it is already settled, its outcome. False while waiting."""
    x = st.x[i]
    n = st.G.shape[1]
    if not closed_loop(law, tape, row, s, x, 0.0, wk.f1):
        return False
    wk.W1[:] = s.W
    wk.G1[:] = s.out[n:]
    V = s.V[0]
    settled = False
    if opt.settle and V < opt.V_settle:
        verdict = judge_one(law, tape, row, s, wk, opt, x, 0.0, wk.G1)
        if verdict == WAITING:
            return False
        settled = verdict == REACHED
    st.f[i] = wk.f1
    st.G[i] = wk.G1
    st.V[i] = V
    st.min_W[i] = wk.W1
    st.last_outside[i] = 0 if _outside(law, opt, x) else -1
    if st.samples.shape[1]:
        st.samples[i, 0] = x
    # Initial step from the size of the state and of its rate (Hairer, Norsett & Wanner,
    # II.4): a hundredth of the time the rate takes to change the state by its own scale.
    d0 = d1 = 0.0
    for e in range(x.shape[0]):
        scale = opt.atol + opt.rtol * abs(x[e])
        d0 += (x[e] / scale) ** 2
        d1 += (wk.f1[e] / scale) ** 2
    d0, d1 = math.sqrt(d0 / x.shape[0]), math.sqrt(d1 / x.shape[0])
    h0 = 0.01 * d0 / d1 if d0 > 1e-5 and d1 > 1e-5 else 1e-6
    st.h[i] = min(max(h0, 1e-6), opt.h_max)
    st.started[i] = True
    if settled:
        st.settled[i] = True
        st.status[i] = REACHED
    return True


@inlined
def _advance(
    law: Law,
    tape: Tape,
    row: int,
    s: Scratch,
    wk: StepWork,
    pair: Tableau,
    opt: Settings,
    grid: Array,
    st: BatchState,
    i: int,
) -> bool:
    """One step attempt of trajectory i, and when it is accepted its samples, settling
    (V < V_settle at rest: `reached`, stopped), leaving D(V) (some W_i below
    DOMAIN_EDGE: `crossed`, stopped) and its outcome at t_final. False while waiting."""
    t0 = st.t[i]
    h = min(st.h[i], opt.t_final - t0)
    # The last step lands on t_final exactly, not on a sum of rounded steps.
    t1 = opt.t_final if st.h[i] >= opt.t_final - t0 else t0 + h
    ran, error, crossed = attempt(
        law, tape, row, s, wk, pair, opt, st.x[i], st.f[i], st.G[i], t0, h, t1
    )
    if not ran:
        return False
    ok = error <= 1.0
    if ok:
        verdict = RUNNING  # not judged yet
        if opt.settle and wk.V1[0] < opt.V_settle:
            verdict = judge_one(law, tape, row, s, wk, opt, wk.x1, t1, wk.G1)
            if verdict == WAITING:
                return False
        settled = verdict == REACHED
        status = REACHED if settled else RUNNING
        for value in wk.W1:
            if value < DOMAIN_EDGE:
                status = CROSSED
        if status == RUNNING and t1 >= opt.t_final:  # reached, trapped or moving
            if verdict == RUNNING:  # the same state judged again would say the same
                verdict = judge_one(law, tape, row, s, wk, opt, wk.x1, t1, wk.G1)
                if verdict == WAITING:
                    return False
            status = verdict
        # Every evaluation is in: the step is committed.
        _sample(law, opt, grid, st, i, h, t1, wk)
        st.x[i] = wk.x1
        st.f[i] = wk.f1
        st.t[i] = t1
        st.G[i] = wk.G1
        st.V[i] = wk.V1[0]
        for j in range(wk.W1.shape[0]):
            st.min_W[i, j] = _minimum(st.min_W[i, j], wk.W1[j])
        st.steps[i] += 1
        st.settled[i] = settled
        st.status[i] = status
    else:
        st.rejected[i] += 1
    factor = min(max(0.9 * error ** (-1.0 / (pair.embedded_order + 1)), 0.2), 5.0)
    if not ok:
        factor = min(factor, 0.9)
    if np.isinf(error):
        factor = 0.25
    st.h[i] = min(h * factor, opt.h_max)
    if st.status[i] == RUNNING and st.h[i] < opt.h_min:
        st.status[i] = CROSSED if crossed else FAILED
    if st.status[i] == RUNNING and st.steps[i] + st.rejected[i] >= opt.max_steps:
        st.status[i] = FAILED
    return True


@inlined
def _sample(
    law: Law, opt: Settings, grid: Array, st: BatchState, i: int, h: float, t1: float, wk: StepWork
) -> None:
    """At each output-grid time in (t, t1] of the accepted step from trajectory i's
    committed state, on its Hermite interpolant: whether the end-effector is outside the
    reach tolerance there, and the state itself when the trajectories are kept."""
    t0, x0, f0, x1, f1 = st.t[i], st.x[i], st.f[i], wk.x1, wk.f1
    keep = st.samples.shape[1] > 0
    at = wk.Z if keep else wk.Z[0:2]  # free once the step is in; p alone unless kept
    lo, hi = np.searchsorted(grid, t0, side="right"), np.searchsorted(grid, t1, side="right")
    for index in range(lo, hi):
        fraction = min(max((grid[index] - t0) / h, 0.0), 1.0)
        hermite(x0, f0, x1, f1, h, fraction, at)
        if _outside(law, opt, at):
            st.last_outside[i] = max(st.last_outside[i], index)
        if keep:
            st.samples[i, index] = at


@inlined
def _outside(law: Law, opt: Settings, x: Array) -> bool:
    """The end-effector of state x is farther than the reach tolerance from the target."""
    return math.hypot(x[0] - law.gains[0], x[1] - law.gains[1]) > opt.reach_tolerance


@inlined
def _minimum(a: float, b: float) -> float:
    """min(a, b), NaN if either is (as np.minimum)."""
    return np.nan if np.isnan(a) or np.isnan(b) else min(a, b)


@compiled_nogil
def run(
    law: Law,
    tape: Tape,
    pair: Tableau,
    opt: Settings,
    grid: Array,
    st: BatchState,
    chunk: NDArray[np.int64],
    first: int,
    stride: int,
) -> None:
    """The trajectories of every `stride`-th group of `GROUP` of the chunk from group
    `first`, each from where it is to its end, or until it waits for avoidance values;
    trajectory chunk[j] is the tape's row j."""
    n, k = st.G.shape[1], st.min_W.shape[1]
    owners = scratch(n, k, law.Ob.shape[0]), step_work(n, k, pair.b.shape[0])
    s, wk = borrowed(owners[0]), borrowed(owners[1])
    # The caller holds the arguments' arrays for the call.
    law, tape, pair, grid, st = (
        borrowed(law),
        borrowed(tape),
        borrowed(pair),
        borrowed(grid),
        borrowed(st),
    )
    waits = tape.waiting.shape[0] > 0
    for group in range(first, (chunk.shape[0] + GROUP - 1) // GROUP, stride):
        for row in range(group * GROUP, min((group + 1) * GROUP, chunk.shape[0])):
            i = chunk[row]
            while st.status[i] == RUNNING and not (waits and tape.waiting[row]):
                s.used[0] = 0
                if st.started[i]:
                    done = _advance(law, tape, row, s, wk, pair, opt, grid, st, i)
                else:
                    done = _begin(law, tape, row, s, wk, opt, st, i)
                if done and waits:
                    tape.have[row] = 0  # the next unit starts a tape of its own
    _hold(owners)  # the views of the work space use its memory until here


@internal
def _hold(owners: tuple[Scratch, StepWork]) -> None:
    """Nothing: a last use of the work space, so that it lives until here."""
