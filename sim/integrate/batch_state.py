"""The per-trajectory bookkeeping of a batch of kinematic runs, while they run, and the
summaries it gives when they have finished (`BatchState.result`)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from sim.choices import Array, BoolArray
from sim.integrate.batch_result import BatchResult
from sim.integrate.options import BatchOptions
from sim.outcome import REACHED

RUNNING = -1  # the status of a run not yet finished: no index into `sim.outcome.OUTCOMES`


class BatchState(NamedTuple):
    """Per-trajectory bookkeeping of one batch (r trajectories, k avoidance functions,
    an arm of n joints, m = 2 + 2n): a named tuple of arrays, as compiled code takes it
    (`sim.integrate.batch_loop`), each trajectory's row written by its own work alone.

    Attributes:
        x: The state at t (r, m).
        f: x' there (r, m).
        G: G there (r, n) [rad/s^2].
        V: V there (r,).
        t: The time reached [s] (r,).
        h: The next step [s] (r,).
        status: RUNNING, or an index into `sim.outcome.OUTCOMES` (r,).
        started: Whether the run has its start evaluated (r,).
        last_outside: The last output-grid index outside the reach tolerance, -1 if none
            (r,).
        min_W: The smallest value of each W_i so far (r, k).
        steps: Accepted steps (r,).
        rejected: Rejected steps (r,).
        settled: Stopped early by the V criterion (r,).
        samples: The states on the output grid, NaN until reached (r, grid, m); (r, 0, m)
            when the trajectories are not kept.
    """

    x: Array
    f: Array
    G: Array
    V: Array
    t: Array
    h: Array
    status: NDArray[np.int8]
    started: BoolArray
    last_outside: NDArray[np.int64]
    min_W: Array
    steps: NDArray[np.int64]
    rejected: NDArray[np.int64]
    settled: BoolArray
    samples: Array

    @classmethod
    def start(cls, x0: Array, k: int, joints: int, grid: Array, keep: bool) -> BatchState:
        """Runs from states x0 (r, 2 + 2n) not yet started, with k avoidance functions,
        on the output grid [s], keeping every state on it if `keep`."""
        n = len(x0)
        return cls(
            x=np.array(x0, dtype=np.float64),
            f=np.zeros_like(x0, dtype=np.float64),
            G=np.zeros((n, joints)),
            V=np.zeros(n),
            t=np.zeros(n),
            h=np.zeros(n),
            status=np.full(n, RUNNING, dtype=np.int8),
            started=np.zeros(n, dtype=bool),
            last_outside=np.full(n, -1, dtype=np.int64),
            min_W=np.full((n, k), np.inf),
            steps=np.zeros(n, dtype=np.int64),
            rejected=np.zeros(n, dtype=np.int64),
            settled=np.zeros(n, dtype=bool),
            samples=np.full((n, len(grid) if keep else 0, x0.shape[1]), np.nan),
        )

    def result(
        self, names: tuple[str, ...], opts: BatchOptions, grid: Array, target: Array
    ) -> BatchResult:
        """The summaries of the finished runs.

        Args:
            names: Avoidance function names.
            opts: What the batch was integrated with.
            grid: The output grid [s].
            target: The end-effector target (2,) [m].

        Returns:
            Per-trajectory summaries.
        """
        reached = self.status == REACHED
        first_inside = np.minimum(self.last_outside + 1, len(grid) - 1)
        time_to_reach = np.where(reached, grid[first_inside], np.nan)
        return BatchResult(
            outcome=self.status.astype(np.int8),
            time_to_reach=time_to_reach,
            t_end=self.t.copy(),
            final=self.x.copy(),
            distance=np.hypot(*(self.x[:, 0:2] - target).T),
            min_W=self.min_W,
            steps=self.steps,
            rejected=self.rejected,
            settled=self.settled,
            names=names,
            options=opts,
            times=grid,
            trajectories=self.samples if opts.keep_trajectories else None,
        )
