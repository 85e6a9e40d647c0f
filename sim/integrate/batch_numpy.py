"""Many kinematic closed-loop runs at once, with one outcome per run: the NumPy
integrator that the compiled one (`sim.integrate.batch`) replaces, kept until the
compiled one is shown to give its outcomes and states (`tests/test_integrate_batch.py`).

System (4) under u = -alpha w - G (`sim.integrate.kinematic`) is integrated for a batch
of initial states (r, 2 + 2 n) by a vectorised Runge-Kutta method (`sim.integrate.ark`: the
additive pair ARK3(2)4L[2]SA, its stiff part implicit) in which every trajectory has its
own time, step size and error control, so a trajectory in a violent transient near a
wall takes small steps without holding back the others, and one that has finished
(settled, left D(V), failed) drops out of the batch. Each run ends in one of `OUTCOMES`,
judged from its last state (`sim.integrate.outcomes`).

Settling early (`settle`). V is nonincreasing and V >= F + 1/2 |w|^2 with F = 1/2 |p - p*|^2,
so once V < V_settle = 1/2 min(reach_tolerance, rest_speed)^2 the distance stays below the
tolerance and |w| below rest_speed for ever. A run that gets there at rest is `reached`
and stops: its summary is its state then, t_end < t_final. Without `settle` every run
goes on to t_final (the tests compare those final states with LSODA's).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from controller import LyapunovController
from sim.common import Array
from sim.errors import SimError
from sim.integrate.ark import hermite, step
from sim.integrate.batch_state import RUNNING, BatchState
from sim.integrate.kinematic import DOMAIN_EDGE, state_width
from sim.integrate.options import BatchOptions
from sim.integrate.outcomes import CROSSED, FAILED, REACHED, BatchResult, judge
from sim.integrate.rhs import Eval, evaluate, min_W
from sim.integrate.tableau import METHODS, Tableau

Index = NDArray[np.intp]


def integrate_batch_numpy(
    controller: LyapunovController,
    x0: Array,
    options: BatchOptions | None = None,
    progress: Callable[[int], object] | None = None,
) -> BatchResult:
    """Integrate the kinematic closed loop from each initial state and classify the runs.

    Args:
        controller: The control law, shared by all runs.
        x0: Initial states (r, 2 + 2 n): (p, q, w) (`sim.integrate.kinematic`).
        options: Tolerances, thresholds and output; defaults when None.
        progress: Called with the number of runs that have just finished.

    Returns:
        Per-trajectory summaries (and the sampled trajectories when asked for).

    Raises:
        SimError: An initial state is not a finite (r, 2 + 2 n) array inside D(V).
    """
    opts = options or BatchOptions()
    x0 = np.asarray(x0, dtype=float)
    width = state_width(controller.geometry.joints)
    if x0.ndim != 2 or x0.shape[1] != width or not np.all(np.isfinite(x0)):
        raise SimError(f"initial states must be a finite (r, {width}) array, got shape {x0.shape}")
    n, k = len(x0), len(controller.names)
    W0 = evaluate(controller, x0).W if n else np.zeros((0, k))
    if n and not np.all(min_W(W0) > DOMAIN_EDGE):
        bad = int(np.flatnonzero(~(min_W(W0) > DOMAIN_EDGE))[0])
        raise SimError(f"initial state {bad} lies outside D(V): some W_i <= {DOMAIN_EDGE}")
    tableau = METHODS[opts.method]
    alpha = np.array(controller.gains.alpha)
    grid = opts.grid()
    st = BatchState.start(x0, k, controller.geometry.joints, grid, opts.keep_trajectories)
    target = np.array((controller.target.x, controller.target.y))
    while True:
        done = _start_more(controller, st, opts, grid, target)
        run = np.flatnonzero(st.started & (st.status == RUNNING))
        if run.size:
            done += _advance(controller, tableau, st, run, opts, grid, target, alpha)
        if progress is not None and done:
            progress(done)
        if run.size == 0 and st.started.all():
            break
    return st.result(controller.names, opts, grid, target)


def _start_more(
    controller: LyapunovController,
    st: BatchState,
    opts: BatchOptions,
    grid: Array,
    target: Array,
) -> int:
    """Start waiting runs when fewer than half a batch are running; returns how many of
    them are finished at once (already settled)."""
    running = int(np.count_nonzero(st.started & (st.status == RUNNING)))
    if running > opts.batch_size // 2 or st.started.all():
        return 0
    new = np.flatnonzero(~st.started)[: opts.batch_size - running]
    st.started[new] = True
    x = st.x[new]
    ev = evaluate(controller, x)
    st.f[new], st.G[new], st.V[new] = ev.xdot, ev.G, ev.V
    st.min_W[new] = ev.W
    outside = np.hypot(*(x[:, 0:2] - target).T) > opts.reach_tolerance
    st.last_outside[new] = np.where(outside, 0, -1)
    if st.samples.shape[1]:
        st.samples[new, 0] = x
    # Initial step from the size of the state and of its rate (Hairer, Norsett & Wanner,
    # II.4): a hundredth of the time the rate takes to change the state by its own scale.
    scale = opts.atol + opts.rtol * np.abs(x)
    d0 = np.sqrt(np.mean((x / scale) ** 2, axis=1))
    d1 = np.sqrt(np.mean((ev.xdot / scale) ** 2, axis=1))
    with np.errstate(divide="ignore", invalid="ignore"):
        h0 = np.where((d0 > 1e-5) & (d1 > 1e-5), 0.01 * d0 / d1, 1e-6)
    st.h[new] = np.clip(h0, 1e-6, opts.h_max)
    _settle(controller, st, new, ev, x, opts)
    return int(np.count_nonzero(st.status[new] != RUNNING))


def _settle(
    controller: LyapunovController,
    st: BatchState,
    idx: Index,
    ev: Eval,
    x: Array,
    opts: BatchOptions,
) -> None:
    """Mark runs that are at rest with V < V_settle as settled (`reached`, stopped)."""
    if not opts.settle:
        return
    low = np.flatnonzero(ev.V < opts.V_settle)
    if low.size == 0:
        return
    settle = low[judge(controller, x[low], ev.G[low], opts) == REACHED]
    st.settled[idx[settle]] = True
    st.status[idx[settle]] = REACHED


def _advance(
    controller: LyapunovController,
    tableau: Tableau,
    st: BatchState,
    run: Index,
    opts: BatchOptions,
    grid: Array,
    target: Array,
    alpha: Array,
) -> int:
    """One step attempt of every running trajectory; returns how many finished."""
    t0, x0, f0, G0 = st.t[run], st.x[run], st.f[run], st.G[run]
    h = np.minimum(st.h[run], opts.t_final - t0)
    # The last step lands on t_final exactly, not on a sum of rounded steps.
    last = st.h[run] >= opts.t_final - t0
    attempt = step(controller, tableau, alpha, x0, f0, G0, h, opts)
    ok = attempt.error <= 1.0
    acc = run[ok]
    t1 = np.where(last, opts.t_final, t0 + h)[ok]
    if acc.size:
        x1 = attempt.x1[ok]
        end = Eval(attempt.end.xdot[ok], attempt.end.W[ok], attempt.end.V[ok], attempt.end.G[ok])
        _sample(st, acc, t0[ok], x0[ok], f0[ok], x1, end.xdot, h[ok], t1, grid, target, opts)
        st.x[acc], st.f[acc], st.t[acc] = x1, end.xdot, t1
        st.G[acc], st.V[acc] = end.G, end.V
        st.min_W[acc] = np.minimum(st.min_W[acc], end.W)
        st.steps[acc] += 1
        _settle(controller, st, acc, end, x1, opts)
        left = min_W(end.W) < DOMAIN_EDGE
        st.status[acc[left]] = CROSSED
        finished = (st.status[acc] == RUNNING) & (t1 >= opts.t_final)
        # Outcome of the runs that got to t_final: reached, trapped or moving.
        st.status[acc[finished]] = judge(controller, st.x[acc[finished]], end.G[finished], opts)
    st.rejected[run[~ok]] += 1
    # Step size: the usual 0.9 (1 / err)^(1 / (q + 1)) within [0.2, 5], no growth after a
    # rejection, a quarter where the step left D(V) or gave no finite estimate.
    with np.errstate(divide="ignore"):
        factor = 0.9 * attempt.error ** (-1.0 / (tableau.embedded_order + 1))
    factor = np.clip(factor, 0.2, 5.0)
    factor = np.where(ok, factor, np.minimum(factor, 0.9))
    factor = np.where(np.isinf(attempt.error), 0.25, factor)
    st.h[run] = np.minimum(h * factor, opts.h_max)
    still = st.status[run] == RUNNING
    tiny = still & (st.h[run] < opts.h_min)
    # A step of h_min that still crosses W = 0 puts the state on the wall to within what
    # the solver can resolve: the run has left D(V). Any other collapse is a failure.
    st.status[run[tiny & attempt.crossed]] = CROSSED
    st.status[run[tiny & ~attempt.crossed]] = FAILED
    too_long = (st.status[run] == RUNNING) & (st.steps[run] + st.rejected[run] >= opts.max_steps)
    st.status[run[too_long]] = FAILED
    return int(np.count_nonzero(st.status[run] != RUNNING))


def _sample(
    st: BatchState,
    acc: Index,
    t0: Array,
    x0: Array,
    f0: Array,
    x1: Array,
    f1: Array,
    h: Array,
    t1: Array,
    grid: Array,
    target: Array,
    opts: BatchOptions,
) -> None:
    """Record, at each output-grid time inside accepted steps, whether it was outside."""
    lo = np.searchsorted(grid, t0, side="right")
    hi = np.searchsorted(grid, t1, side="right")
    count = hi - lo
    if not count.any():
        return
    owner = np.repeat(np.arange(len(acc)), count)
    index = lo[owner] + (np.arange(owner.size) - np.repeat(np.cumsum(count) - count, count))
    s = np.clip((grid[index] - t0[owner]) / h[owner], 0.0, 1.0)
    x = hermite(x0[owner], f0[owner], x1[owner], f1[owner], h[owner], s)
    outside = np.hypot(*(x[:, 0:2] - target).T) > opts.reach_tolerance
    if outside.any():
        np.maximum.at(st.last_outside, acc[owner[outside]], index[outside])
    if st.samples.shape[1]:
        st.samples[acc[owner], index] = x
