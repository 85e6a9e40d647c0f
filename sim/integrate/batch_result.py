"""The summaries of a batch of kinematic runs (`BatchResult`), each run's outcome an
index into `sim.outcome.OUTCOMES`, so that a batch keeps them in an int8 array; how
each outcome is judged: `sim.integrate.judge`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sim.choices import Array, BoolArray
from sim.integrate.options import BatchOptions
from sim.outcome import FAILED, KINEMATIC_OUTCOMES, OUTCOMES


def outcome_counts(outcome: NDArray[np.int8]) -> dict[str, int]:
    """Number of runs per kinematic outcome, each listed, of indices into `OUTCOMES` (n,)."""
    return {name: int(np.sum(outcome == OUTCOMES.index(name))) for name in KINEMATIC_OUTCOMES}


@dataclass(frozen=True)
class BatchResult:
    """Per-trajectory summaries of a batch (n trajectories, k avoidance functions).

    Attributes:
        outcome: Index into `sim.outcome.OUTCOMES` (n,).
        time_to_reach: First output-grid time after which the distance stays within
            the tolerance; NaN unless reached [s] (n,).
        t_end: Time the run stopped: t_final, or earlier when settled, left D(V) or
            failed [s] (n,).
        final: State at t_end (n, 2 + 2 joints).
        distance: End-effector distance to the target at t_end [m] (n,).
        min_W: Smallest value of each W_i at the start and the ends of accepted steps
            (n, k).
        steps: Accepted steps (n,).
        rejected: Rejected steps (n,).
        settled: Stopped early by the V criterion (n,).
        names: Avoidance function names, the columns of `min_W`.
        options: What the batch was integrated with.
        times: The output grid [s].
        trajectories: States on the output grid, NaN after t_end (n, len(times),
            2 + 2 joints),
            when asked for.
    """

    outcome: NDArray[np.int8]
    time_to_reach: Array
    t_end: Array
    final: Array
    distance: Array
    min_W: Array
    steps: NDArray[np.int64]
    rejected: NDArray[np.int64]
    settled: BoolArray
    names: tuple[str, ...]
    options: BatchOptions
    times: Array
    trajectories: Array | None = None

    def counts(self) -> dict[str, int]:
        """Number of trajectories per outcome, every outcome listed."""
        return outcome_counts(self.outcome)

    @classmethod
    def joined(cls, parts: list[BatchResult]) -> BatchResult:
        """The results of batches run one after another, as one (same options, names)."""
        first = parts[0]
        arrays = (
            "outcome",
            "time_to_reach",
            "t_end",
            "final",
            "distance",
            "min_W",
            "steps",
            "rejected",
            "settled",
        )
        joined = {name: np.concatenate([getattr(p, name) for p in parts]) for name in arrays}
        trajectories = None
        if first.trajectories is not None:
            trajectories = np.concatenate([p.trajectories for p in parts])
        return cls(
            **joined,
            names=first.names,
            options=first.options,
            times=first.times,
            trajectories=trajectories,
        )

    @classmethod
    def failed(cls, x0: Array, names: tuple[str, ...], options: BatchOptions) -> BatchResult:
        """Runs that could not be integrated (their chunk raised): `failed` at their start
        states x0 (n, 2 + 2 joints), with no time to reach, distance or W."""
        n, grid, width = len(x0), options.grid(), np.shape(x0)[1]
        keep = options.keep_trajectories
        trajectories = np.full((n, len(grid), width), np.nan) if keep else None
        return cls(
            outcome=np.full(n, FAILED, dtype=np.int8),
            time_to_reach=np.full(n, np.nan),
            t_end=np.zeros(n),
            final=np.array(x0, dtype=float),
            distance=np.full(n, np.nan),
            min_W=np.full((n, len(names)), np.nan),
            steps=np.zeros(n, dtype=np.int64),
            rejected=np.zeros(n, dtype=np.int64),
            settled=np.zeros(n, dtype=bool),
            names=names,
            options=options,
            times=grid,
            trajectories=trajectories,
        )

    def outcome_names(self) -> list[str]:
        """The outcome of each trajectory by name."""
        return [OUTCOMES[i] for i in self.outcome]
