"""The region-of-attraction map: runs from rest at every grid cell inside D(V), the traps
they end in, and the map's JSON summary."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from controller import LyapunovController
from sim.common import Array, BoolArray
from sim.errors import RunFailed
from sim.integrate.batch import integrate_or_error
from sim.integrate.outcomes import CROSSED, TRAPPED, BatchResult, outcome_counts
from sim.outcome import KINEMATIC_OUTCOMES, LETTERS, OUTCOMES, legend
from sim.scenario import Scenario
from sim.studies.sweep.domain import grid_axes, grid_configurations, in_domain, initial_state
from sim.studies.sweep.header import summary_header
from sim.studies.sweep.options import Progress, SweepOptions
from sim.studies.sweep.starts import FailedChunk, integrate_starts

# Final configurations of trapped runs closer than this are one trap [rad].
TRAP_RESOLUTION = 1e-2


@dataclass(frozen=True)
class Trap:
    """Trapped runs whose final configurations fall in one cell of `TRAP_RESOLUTION`.

    Attributes:
        count: How many runs end there.
        theta_deg: Their mean final joint angles [deg].
        ee: Their mean final end-effector position [m].
        distance: Their mean distance to the target [m].
        smallest_W_there: The three smallest avoidance functions at the mean final state,
            by name (the obstacle the arm is stuck against) [m or rad].
    """

    count: int
    theta_deg: list[float]
    ee: list[float]
    distance: float
    smallest_W_there: dict[str, float]

    def to_json(self) -> dict[str, Any]:
        """The trap as the summary's `traps` lists it."""
        return asdict(self)


@dataclass(frozen=True)
class RoaMap:
    """Outcomes of runs from rest on a grid of configurations.

    Attributes:
        scenario: What was run.
        theta1: Grid axis (n1,) [rad].
        theta2: Grid axis (n2,) [rad].
        inside: Which cells are inside the domain (n1, n2).
        result: The runs of the inside cells, in row-major (theta1, theta2) order.
        own: The run of the scenario's own initial state.
        errors: Chunks that raised; their starts are `failed`, the others kept.
    """

    scenario: Scenario
    theta1: Array
    theta2: Array
    inside: BoolArray
    result: BatchResult
    own: BatchResult
    errors: tuple[FailedChunk, ...] = ()

    def outcome_grid(self) -> NDArray[np.int8]:
        """Outcome index per cell (n1, n2); -1 outside the domain."""
        grid = np.full(self.inside.shape, -1, dtype=np.int8)
        grid[self.inside] = self.result.outcome
        return grid

    def time_grid(self) -> Array:
        """Time to reach per cell (n1, n2); NaN where not reached or outside [s]."""
        grid = np.full(self.inside.shape, np.nan)
        grid[self.inside] = self.result.time_to_reach
        return grid

    def configurations(self) -> Array:
        """Configurations of the inside cells (m, 2), in the order of `result` [rad]."""
        return grid_configurations(self.theta1, self.theta2)[self.inside.ravel()]

    def traps(self) -> list[Trap]:
        """Where the trapped runs end, most frequent first (`trap_sites`)."""
        return trap_sites(self.result, self.scenario.controller())


def roa_grid(scenario: Scenario, grid: int) -> tuple[Array, Array, BoolArray]:
    """The map's axes theta1 (n,), theta2 (n,) [rad] and which cells are inside (n, n)."""
    theta1, theta2 = grid_axes(scenario, grid)
    q = grid_configurations(theta1, theta2)
    inside = in_domain(scenario, scenario.controller(), q)
    return theta1, theta2, inside.reshape(len(theta1), len(theta2))


def roa_map(
    scenario: Scenario,
    options: SweepOptions,
    progress: Progress | None = None,
    workers: int | None = 1,
    scheduler: str | None = None,
) -> RoaMap:
    """Integrate from rest at every grid cell inside the domain, and the scenario's start.

    Args:
        scenario: The scenario (its variant decides the domain).
        options: Grid size, end time, tolerances.
        progress: Called with the number of runs just finished.
        workers: Local worker processes, each integrating `CHUNK` starts at a time; 1
            (the default) runs here, the law using every core.
        scheduler: Address of a Dask scheduler (tcp://HOST:PORT) to run the chunks on.

    Returns:
        The map, the same whoever ran it.
    """
    theta1, theta2, inside = roa_grid(scenario, options.grid)
    q = grid_configurations(theta1, theta2)[inside.ravel()]
    result, errors = integrate_starts(scenario, q, options, progress, workers, scheduler)
    batch = options.batch_options(scenario)
    own = integrate_or_error(
        scenario.control_law(), initial_state(scenario)[None], batch, progress
    )
    if isinstance(own, str):
        raise RunFailed(f"{scenario.name}: the run from the scenario's own start failed: {own}")
    return RoaMap(scenario, theta1, theta2, inside, result, own, errors)


def trap_sites(result: BatchResult, controller: LyapunovController) -> list[Trap]:
    """Distinct final configurations of the trapped runs, most frequent first.

    Final configurations in one cell of a `TRAP_RESOLUTION` grid are one trap. Each gets
    its count, mean angles, end-effector position, distance to the target and its
    smallest avoidance function at the end (the obstacle it is stuck against).
    """
    trapped = np.flatnonzero(result.outcome == TRAPPED)
    if trapped.size == 0:
        return []
    keys = np.round(result.final[trapped, 2:4] / TRAP_RESOLUTION).astype(np.int64)
    _, label, count = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    sites = []
    for site in np.argsort(-count, kind="stable"):
        members = trapped[label.ravel() == site]
        x = result.final[members].mean(axis=0)
        W = controller.avoidance_values(x[0:2], x[2:4]) if result.names else np.zeros(0)
        closest = np.argsort(W, kind="stable")[:3]
        sites.append(
            Trap(
                count=int(count[site]),
                theta_deg=np.degrees(x[2:4]).round(3).tolist(),
                ee=x[0:2].round(4).tolist(),
                distance=round(float(result.distance[members].mean()), 4),
                smallest_W_there={result.names[i]: round(float(W[i]), 5) for i in closest},
            )
        )
    return sites


def roa_summary(m: RoaMap) -> dict[str, Any]:
    """The JSON summary of a map: counts per outcome and branch, traps, the grid itself,
    and `failed_chunks` (starts and error) when a chunk raised."""
    r, grid = m.result, m.outcome_grid()
    q = m.configurations()
    rows = ["".join("." if v < 0 else LETTERS[OUTCOMES[v]] for v in row) for row in grid]
    summary = summary_header(m.scenario, "roa", r.options)
    summary.update(
        {
            "grid": {
                "theta1_deg": np.degrees([m.theta1[0], m.theta1[-1]]).round(6).tolist(),
                "theta2_deg": np.degrees([m.theta2[0], m.theta2[-1]]).round(6).tolist(),
                "cells": list(grid.shape),
                "inside": int(m.inside.sum()),
                "points": "cell centres, at rest: x = (FK(q), q, 0, 0)",
            },
            "counts": r.counts(),
            "branches": {
                "theta2 < 0 (elbow up)": outcome_counts(r.outcome[q[:, 1] < 0]),
                "theta2 > 0 (elbow down)": outcome_counts(r.outcome[q[:, 1] > 0]),
            },
            "time_to_reach": _stats(r.time_to_reach),
            "settled_early": int(r.settled.sum()),
            "traps": [trap.to_json() for trap in m.traps()],
            "crossed_by_W": _left_by_W(r),
            "initial_state": {
                "theta_deg": np.degrees(m.scenario.theta0).round(6).tolist(),
                "omega_deg": np.degrees(m.scenario.omega0).round(6).tolist(),
                "ee": "FK(theta)",
                **_run_summary(m.own, 0),
            },
            "outcome_grid": {
                "legend": legend(KINEMATIC_OUTCOMES) | {".": "outside D(V)"},
                "rows": "theta1 ascending (one row each); columns: theta2 ascending",
                "cells": rows,
            },
        }
    )
    if m.errors:  # only then: a map whose chunks all ran has no such entry
        summary["failed_chunks"] = [chunk.to_json() for chunk in m.errors]
    return summary


def _stats(values: Array) -> dict[str, float] | None:
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return None
    return {
        "min": round(float(finite.min()), 6),
        "median": round(float(np.median(finite)), 6),
        "max": round(float(finite.max()), 6),
    }


def _run_summary(result: BatchResult, i: int) -> dict[str, Any]:
    """One run's outcome, time to reach, end and smallest W."""
    ttr = result.time_to_reach[i]
    k = int(np.argmin(result.min_W[i])) if result.names else -1
    return {
        "outcome": OUTCOMES[result.outcome[i]],
        "time_to_reach": None if np.isnan(ttr) else round(float(ttr), 6),
        "t_end": round(float(result.t_end[i]), 6),
        "final_theta_deg": np.degrees(result.final[i, 2:4]).round(4).tolist(),
        "final_distance": float(result.distance[i]),
        "smallest_W": None if k < 0 else {result.names[k]: float(result.min_W[i, k])},
    }


def _left_by_W(r: BatchResult) -> dict[str, int]:
    left = np.flatnonzero(r.outcome == CROSSED)
    names = [r.names[int(np.argmin(r.min_W[i]))] for i in left]
    return {name: names.count(name) for name in sorted(set(names))}
