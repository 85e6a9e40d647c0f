"""Kinematic runs of any control law one start at a time, summarised as a batch.

The batched integrator (`sim.integrate.batch`) is built around the paper's compiled
law; a law without it (the CBF-QP filter, whose QP runs in Python) integrates each start
by LSODA (`sim.integrate.kinematic.simulate_kinematic`, at the batch options' rtol and
atol) and is judged from its end, more simply than the batched runs are:

- left_domain: the run stopped where a W_i reached 0;
- failed: the solver failed;
- reached: within reach_tolerance of the target at t_final (as the physics maps judge);
- trapped: elsewhere with |w_j| < rest_speed;
- moving: neither.

`min_W` is the smallest of each W_i over the run's samples (the output grid).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from controller.law import ControlLaw
from sim.common import Array
from sim.integrate.kinematic import simulate_kinematic
from sim.integrate.options import BatchOptions
from sim.integrate.outcomes import FAILED, LEFT_DOMAIN, MOVING, REACHED, TRAPPED, BatchResult
from sim.trajectory import time_to_reach

JUDGED = (
    "one start at a time by LSODA; left_domain: stopped at a W_i = 0; failed: the solver "
    "failed; else at t_final: reached within reach_tolerance, trapped with |w_j| < "
    "rest_speed elsewhere, else moving"
)


def integrate_each(
    law: ControlLaw,
    x0: Array,
    target: tuple[float, float],
    options: BatchOptions,
    progress: Callable[[int], object] | None = None,
) -> BatchResult:
    """Integrate the kinematic closed loop from each state x0 (n, 6) and judge the runs.

    Args:
        law: The control law.
        x0: Initial states (n, 6): (x1, x2, theta1, theta2, omega1, omega2).
        target: The end-effector target [m].
        options: t_final, tolerances, output step and thresholds.
        progress: Called with 1 after each run.

    Returns:
        Per-trajectory summaries, as `integrate_batch` gives them (no step counts).
    """
    n, k = len(x0), len(law.names)
    outcome = np.full(n, FAILED, dtype=np.int8)
    reach, t_end = np.full(n, np.nan), np.zeros(n)
    final, distance = np.array(x0, dtype=float), np.full(n, np.nan)
    lowest = np.full((n, k), np.nan)
    for i, x in enumerate(x0):
        tr = simulate_kinematic(
            law, x, options.t_final, options.output_step, options.rtol, options.atol
        )
        d = np.hypot(tr.p[:, 0] - target[0], tr.p[:, 1] - target[1])
        final[i] = np.concatenate((tr.p[-1], tr.q[-1], tr.w[-1]))
        t_end[i], distance[i] = tr.t[-1], d[-1]
        if k:
            lowest[i] = tr.W.min(axis=0)
        slow = bool(np.all(np.abs(tr.w[-1]) < options.rest_speed))
        if tr.stop is not None:
            outcome[i] = LEFT_DOMAIN if tr.stop.left_domain else FAILED
        elif d[-1] < options.reach_tolerance:
            outcome[i] = REACHED
            reached = time_to_reach(tr.t, d, options.reach_tolerance)
            reach[i] = np.nan if reached is None else reached
        else:
            outcome[i] = TRAPPED if slow else MOVING
        if progress is not None:
            progress(1)
    return BatchResult(
        outcome=outcome,
        time_to_reach=reach,
        t_end=t_end,
        final=final,
        distance=distance,
        min_W=lowest,
        steps=np.zeros(n, dtype=np.int64),
        rejected=np.zeros(n, dtype=np.int64),
        settled=np.zeros(n, dtype=bool),
        names=law.names,
        options=options,
        times=options.grid(),
    )
