"""The per-start reference of the batched integrator (`integrate_reference`): one LSODA
run per initial state, summarised as `sim.integrate.batch.integrate_batch` summarises its
runs, so that the two compare one for one."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from controller import LyapunovController
from sim.common import Array
from sim.integrate.batch import BatchState
from sim.integrate.kinematic import ATOL, RTOL, simulate_kinematic
from sim.integrate.options import BatchOptions
from sim.integrate.outcomes import FAILED, LEFT_DOMAIN, BatchResult, judge
from sim.integrate.rhs import evaluate


def integrate_reference(
    controller: LyapunovController,
    x0: Array,
    options: BatchOptions | None = None,
    progress: Callable[[int], object] | None = None,
    tolerances: tuple[float, float] = (RTOL, ATOL),
) -> BatchResult:
    """The same summaries from one `simulate_kinematic` (LSODA) run per state.

    The reference the batched integrator is measured against: a loop of single-trajectory
    solve_ivp calls with a terminal event at W_i = DOMAIN_EDGE, sampled on the same output
    grid and judged by the same thresholds, run to t_final (no early settling).

    Args:
        controller: The control law.
        x0: Initial states (n, 6).
        options: Thresholds and output grid (tolerances and method are LSODA's own).
        progress: Called with 1 after each run.
        tolerances: LSODA's (rtol, atol): the project's tight ones by default, or the
            batch's own, for the per-start loop a user would write at that tolerance.

    Returns:
        Per-trajectory summaries; steps and rejected are 0 (LSODA does not report them).
    """
    opts = options or BatchOptions()
    x0 = np.asarray(x0, dtype=float).reshape(-1, 6)
    grid = opts.grid()
    st = BatchState(x0, len(controller.names), grid, opts.keep_trajectories)
    target = np.array((controller.target.x, controller.target.y))
    st.started[:] = True
    for i, x in enumerate(x0):
        step = opts.t_final / (len(grid) - 1)
        tr = simulate_kinematic(controller, x, opts.t_final, step, *tolerances)
        xs = np.concatenate((tr.p, tr.q, tr.w), axis=1)
        st.x[i], st.t[i] = xs[-1], float(tr.t[-1]) if tr.stop is None else tr.stop.time
        st.min_W[i] = tr.W.min(axis=0)
        outside = np.flatnonzero(tr.distance((target[0], target[1])) > opts.reach_tolerance)
        st.last_outside[i] = outside[-1] if outside.size else -1
        if st.samples is not None:
            st.samples[i, : len(xs)] = xs
        if tr.stop is not None:
            st.status[i] = LEFT_DOMAIN if tr.stop.left_domain else FAILED
        else:
            st.status[i] = judge(controller, xs[-1:], evaluate(controller, xs[-1:]).G, opts)[0]
        if progress is not None:
            progress(1)
    return st.result(controller.names, opts, grid, target)
