"""The per-trajectory bookkeeping of a batch of kinematic runs, while they run, and the
summaries it gives when they have finished (`BatchState.result`)."""

from __future__ import annotations

import numpy as np

from sim.common import Array
from sim.integrate.options import BatchOptions
from sim.integrate.outcomes import REACHED, BatchResult

RUNNING = -1  # the status of a run not yet finished: no index into `sim.outcome.OUTCOMES`


class BatchState:
    """Mutable per-trajectory bookkeeping of one batch (r trajectories, k avoidance
    functions, an arm of n joints).

    Args:
        x0: Initial states (r, 2 + 2 n).
        k: Number of avoidance functions.
        joints: Number of joints n.
        grid: The output grid [s].
        keep: Keep every state on the output grid.
    """

    def __init__(self, x0: Array, k: int, joints: int, grid: Array, keep: bool) -> None:
        n = len(x0)
        self.x = x0.copy()
        self.f = np.zeros_like(x0)
        self.G = np.zeros((n, joints))
        self.V = np.zeros(n)
        self.t = np.zeros(n)
        self.h = np.zeros(n)
        self.status = np.full(n, RUNNING, dtype=np.int8)
        self.started = np.zeros(n, dtype=bool)
        self.last_outside = np.full(n, -1, dtype=np.int64)  # grid index, -1: never
        self.min_W = np.full((n, k), np.inf)
        self.steps = np.zeros(n, dtype=np.int64)
        self.rejected = np.zeros(n, dtype=np.int64)
        self.settled = np.zeros(n, dtype=bool)
        self.samples = np.full((n, len(grid), x0.shape[1]), np.nan) if keep else None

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
            trajectories=self.samples,
        )
