"""Kinematic runs one start at a time by LSODA, summarised as a batch.

The batched integrator (`sim.integrate.batch`) is built around the paper's compiled
law. A law without it (the CBF-QP filter, the potential field, a user's law) integrates
each start by LSODA here (`sim.integrate.kinematic.simulate_kinematic`); the same loop at
the project's tight tolerances is the reference the batched integrator is measured
against, for the paper's law. Each run is sampled on the batch's output grid and ends in
one of the kinematic outcomes (`sim.outcome`):

- crossed: the run stopped where a W_i reached 0; failed: the solver failed (its
  steps past the options' `max_steps` included);
- otherwise at t_final, by the one rule of `sim.outcome.end_state`
  (`sim.integrate.judge.kinematic_end`): for the paper's law with the curvature of its
  potential; for any other law, which has no potential to judge by, as the physics maps
  judge: reached within reach_tolerance of the target, trapped elsewhere with |w_j| <
  rest_speed, else moving.

`min_W` is the smallest of each W_i over the run's samples (the output grid); a stopped
run ends at its stop's time, in its last sampled state.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from controller.laws.base import ControlLaw
from sim.choices import Array
from sim.integrate.batch_result import BatchResult
from sim.integrate.batch_state import BatchState
from sim.integrate.judge import kinematic_end
from sim.integrate.kinematic import simulate_kinematic, state_width
from sim.integrate.options import BatchOptions
from sim.outcome import CROSSED, FAILED, OUTCOMES

JUDGED = (
    "one start at a time by LSODA; crossed: stopped at a W_i = 0; failed: the solver "
    "failed; else at t_final: reached within reach_tolerance, trapped with |w_j| < "
    "rest_speed elsewhere, else moving"
)


def integrate_each(
    law: ControlLaw,
    x0: Array,
    options: BatchOptions,
    progress: Callable[[int], object] | None = None,
    tolerances: tuple[float, float] | None = None,
) -> BatchResult:
    """Integrate the kinematic closed loop from each state x0 (r, 2 + 2 n) and judge the
    runs.

    Args:
        law: The control law.
        x0: Initial states (r, 2 + 2 n): (p, q, w) (`sim.integrate.kinematic`).
        options: t_final, output step and thresholds, LSODA's step budget (`max_steps`),
            and its rtol and atol unless `tolerances` are given.
        progress: Called with 1 after each run.
        tolerances: LSODA's (rtol, atol) instead of the options' (the reference runs at
            `sim.integrate.kinematic`'s tight RTOL, ATOL).

    Returns:
        Per-trajectory summaries, as `integrate_batch` gives them (steps and rejected are
        0: LSODA does not report them).
    """
    joints = law.geometry.joints
    x0 = np.asarray(x0, dtype=float).reshape(-1, state_width(joints))
    grid = options.grid()
    st = BatchState.start(x0, len(law.names), joints, grid, options.keep_trajectories)
    target = np.array((law.target.x, law.target.y))
    rtol, atol = tolerances or (options.rtol, options.atol)
    st.started[:] = True
    for i, x in enumerate(x0):
        tr = simulate_kinematic(
            law, x, options.t_final, options.output_step, rtol, atol, options.max_steps
        )
        xs = np.concatenate((tr.p, tr.q, tr.w), axis=1)
        st.x[i], st.t[i] = xs[-1], float(tr.t[-1]) if tr.stop is None else tr.stop.time
        st.min_W[i] = tr.W.min(axis=0)
        outside = np.flatnonzero(tr.distance((target[0], target[1])) > options.reach_tolerance)
        st.last_outside[i] = outside[-1] if outside.size else -1
        if options.keep_trajectories:
            st.samples[i, : len(xs)] = xs
        end = kinematic_end(law, tr, options)
        if end is not None:
            st.status[i] = OUTCOMES.index(end)
        else:
            st.status[i] = CROSSED if tr.stop is not None and tr.stop.crossed else FAILED
        if progress is not None:
            progress(1)
    return st.result(law.names, options, grid, target)
