"""Many kinematic closed-loop runs at once, with one outcome per run.

System (4) under u = -alpha w - G (`sim.integrate.kinematic`) is integrated for a batch
of initial states (r, 2 + 2 n) by compiled code (`sim.integrate.batch_loop`): each trajectory
from its start to its end by the additive Runge-Kutta pair ARK3(2)4L[2]SA, its stiff
part implicit (`sim.integrate.imex`), with its own time, step size and error control, so
a trajectory in a violent transient near a wall takes small steps without holding back
the others; the trajectories side by side on numba's threads. Each run ends in one of
`OUTCOMES`, judged from its last state (`sim.integrate.judge`). The law is compiled with
its avoidance functions; a user's own are evaluated by their NumPy code at the points
the compiled integrator asks for, a batch of them at a time (`sim.integrate.avoidance_tape`): the
same integrator, slower by those calls.

Settling early (`settle`). V is nonincreasing and V >= F + 1/2 |w|^2 with F = 1/2 |p - p*|^2,
so once V < V_settle = 1/2 min(reach_tolerance, rest_speed)^2 the distance stays below the
tolerance and |w| below rest_speed for ever. A run that gets there at rest is `reached`
and stops: its summary is its state then, t_end < t_final. Without `settle` every run
goes on to t_final (the tests compare those final states with LSODA's).
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from contextlib import nullcontext
from functools import partial

import numba
import numpy as np
from numpy.typing import NDArray

from controller import ArmGeometry, LyapunovController, forward_kinematics
from controller.laws.base import ControlLaw
from sim.choices import Array
from sim.errors import SimError
from sim.integrate.avoidance_tape import Tape, drive, new_tape
from sim.integrate.batch_loop import GROUP, evaluations_per_unit, run
from sim.integrate.batch_result import BatchResult
from sim.integrate.batch_state import BatchState
from sim.integrate.closed_loop import Law, law_of
from sim.integrate.kinematic import DOMAIN_EDGE, split_state, state_width
from sim.integrate.options import BatchOptions, Settings
from sim.integrate.per_start import integrate_each
from sim.integrate.tableau import ARK324, Tableau


def integrate_or_error(
    law: ControlLaw,
    x0: Array,
    options: BatchOptions,
    progress: Callable[[int], object] | None = None,
) -> BatchResult | str:
    """The runs from x0 (r, 2 + 2 n), or the error they raised as one line.

    The paper's law by `integrate_batch`; any other law one start at a time
    (`sim.integrate.per_start`). For a chunk of a distributed sweep: its starts are then
    reported `failed` with the error, and the other chunks kept. A `SimError` (bad
    input, the user's to fix) is raised as it is.
    """
    try:
        if isinstance(law, LyapunovController):
            return integrate_batch(law, x0, options, progress)
        return integrate_each(law, x0, options, progress)
    except SimError:
        raise
    except Exception as err:  # reported with the chunk's starts; the other chunks are kept
        return f"{type(err).__name__}: {err}".splitlines()[0]


def states_at_rest(geometry: ArmGeometry, q: Array) -> Array:
    """Initial states (r, 2 + 2 n) at rest at joint angles q (r, n) [rad]:
    x = (FK(q), q, 0)."""
    q = np.asarray(q, dtype=float).reshape(-1, geometry.joints)
    return np.concatenate((forward_kinematics(geometry, q), q, np.zeros_like(q)), axis=1)


def integrate_batch(
    controller: LyapunovController,
    x0: Array,
    options: BatchOptions | None = None,
    progress: Callable[[int], object] | None = None,
) -> BatchResult:
    """Integrate the kinematic closed loop from each initial state and classify the runs.

    The starts run `batch_size` at a time; each trajectory's numbers are its own, so
    they do not depend on the batch it ran in.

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
    n, k = controller.geometry.joints, len(controller.names)
    width = state_width(n)
    if x0.ndim != 2 or x0.shape[1] != width or not np.all(np.isfinite(x0)):
        raise SimError(f"initial states must be a finite (r, {width}) array, got shape {x0.shape}")
    if len(x0) and k:
        p, q, _ = split_state(x0)
        outside = ~(controller.avoidance_values(p, q, 0.0).min(axis=1) > DOMAIN_EDGE)
        if outside.any():
            bad = int(np.flatnonzero(outside)[0])
            raise SimError(f"initial state {bad} lies outside D(V): some W_i <= {DOMAIN_EDGE}")
    pair = ARK324
    grid = opts.grid()
    st = BatchState.start(x0, k, n, grid, opts.keep_trajectories)
    law, settings = law_of(controller), opts.settings()
    units = evaluations_per_unit(n, len(pair.b))
    # numba's configured count, not get_num_threads(), which would start its OpenMP
    # threads: a process where they have run can no longer fork its pool workers.
    configured: int = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]
    threads = min(configured, -(-min(len(x0), opts.batch_size) // GROUP))
    with ThreadPoolExecutor(threads) if threads > 1 else nullcontext() as pool:
        for first in range(0, len(x0), opts.batch_size):
            chunk = np.arange(first, min(first + opts.batch_size, len(x0)), dtype=np.int64)
            tape = new_tape(0 if law.compiled else len(chunk), units, n, k)
            work = (law, tape, pair, settings, grid, st, chunk)
            drive(partial(_run, pool, threads, work), controller, tape)
            if progress is not None:
                progress(len(chunk))
    target = np.array((controller.target.x, controller.target.y))
    return st.result(controller.names, opts, grid, target)


def _run(
    pool: ThreadPoolExecutor | None,
    threads: int,
    work: tuple[Law, Tape, Tableau, Settings, Array, BatchState, NDArray[np.int64]],
) -> None:
    """`batch_loop.run` of a chunk's trajectories to their ends (or until they wait for a
    tape) on `threads` Python threads, each running compiled code without Python's lock
    on its share of the chunk. Not numba's parallel regions: a process whose numba
    threads have started can no longer fork its workers (`sim.studies.parallel`)."""
    if pool is None:
        run(*work, 0, 1)
        return
    for future in [pool.submit(run, *work, first, threads) for first in range(threads)]:
        future.result()
