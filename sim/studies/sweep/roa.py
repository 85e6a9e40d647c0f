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
from sim.integrate.batch_result import BatchResult, outcome_counts
from sim.integrate.kinematic import split_state
from sim.outcome import CROSSED, KINEMATIC_OUTCOMES, LETTERS, OUTCOMES, TRAPPED, legend
from sim.scenario import Scenario
from sim.studies.sweep.domain import (
    DEFAULT_AXES,
    axis_name,
    grid_axes,
    grid_configurations,
    in_domain,
    initial_state,
)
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
        theta_deg: Their mean final joint angles, every joint [deg].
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
    """Outcomes of runs from rest on a grid of configurations: a plane through the start
    space, two joints varied and the others at the scenario's start.

    Attributes:
        scenario: What was run.
        axes: The two joints varied (0-based), rows and columns of the grid.
        first: Grid axis of joint axes[0] (n1,) [rad].
        second: Grid axis of joint axes[1] (n2,) [rad].
        inside: Which cells are inside the domain (n1, n2).
        result: The runs of the inside cells, in row-major (first, second) order.
        own: The run of the scenario's own initial state.
        errors: Chunks that raised; their starts are `failed`, the others kept.
    """

    scenario: Scenario
    axes: tuple[int, int]
    first: Array
    second: Array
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
        """Configurations of the inside cells (m, n), in the order of `result` [rad]."""
        grid = grid_configurations(self.scenario, self.first, self.second, self.axes)
        return grid[self.inside.ravel()]

    def traps(self) -> list[Trap]:
        """Where the trapped runs end, most frequent first (`trap_sites`)."""
        return trap_sites(self.result, self.scenario.controller())


def roa_grid(
    scenario: Scenario, grid: int, axes: tuple[int, int] = DEFAULT_AXES
) -> tuple[Array, Array, BoolArray]:
    """The map's grid axes of the joints `axes` (n,), (n,) [rad] and which cells are
    inside (n, n)."""
    first, second = grid_axes(scenario, grid, axes)
    q = grid_configurations(scenario, first, second, axes)
    inside = in_domain(scenario, scenario.controller(), q)
    return first, second, inside.reshape(len(first), len(second))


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
        options: Grid size and axes, end time, tolerances.
        progress: Called with the number of runs just finished.
        workers: Local worker processes, each integrating `CHUNK` starts at a time; 1
            (the default) runs here, the law using every core.
        scheduler: Address of a Dask scheduler (tcp://HOST:PORT) to run the chunks on.

    Returns:
        The map, the same whoever ran it.
    """
    first, second, inside = roa_grid(scenario, options.grid, options.axes)
    q = grid_configurations(scenario, first, second, options.axes)[inside.ravel()]
    result, errors = integrate_starts(scenario, q, options, progress, workers, scheduler)
    batch = options.batch_options(scenario)
    own = integrate_or_error(
        scenario.control_law(), initial_state(scenario)[None], batch, progress
    )
    if isinstance(own, str):
        raise RunFailed(f"{scenario.name}: the run from the scenario's own start failed: {own}")
    return RoaMap(scenario, options.axes, first, second, inside, result, own, errors)


def trap_sites(result: BatchResult, controller: LyapunovController) -> list[Trap]:
    """Distinct final configurations of the trapped runs, most frequent first.

    Final configurations in one cell of a `TRAP_RESOLUTION` grid are one trap. Each gets
    its count, mean angles, end-effector position, distance to the target and its
    smallest avoidance function at the end (the obstacle it is stuck against).
    """
    trapped = np.flatnonzero(result.outcome == TRAPPED)
    if trapped.size == 0:
        return []
    keys = np.round(split_state(result.final[trapped])[1] / TRAP_RESOLUTION).astype(np.int64)
    _, label, count = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    sites = []
    for site in np.argsort(-count, kind="stable"):
        members = trapped[label.ravel() == site]
        p, q, _ = split_state(result.final[members].mean(axis=0))
        W = controller.avoidance_values(p, q) if result.names else np.zeros(0)
        closest = np.argsort(W, kind="stable")[:3]
        sites.append(
            Trap(
                count=int(count[site]),
                theta_deg=np.degrees(q).round(3).tolist(),
                ee=p.round(4).tolist(),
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
    rest = ", ".join(["0"] * m.scenario.geometry.joints)
    summary = summary_header(m.scenario, "roa", r.options)
    summary.update(
        {
            "grid": {
                **plane_json(m.scenario, m.axes, m.first, m.second),
                "cells": list(grid.shape),
                "inside": int(m.inside.sum()),
                "points": f"cell centres, at rest: x = (FK(q), q, {rest})",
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
                "rows": rows_text(m.axes),
                "cells": rows,
            },
        }
    )
    if m.errors:  # only then: a map whose chunks all ran has no such entry
        summary["failed_chunks"] = [chunk.to_json() for chunk in m.errors]
    return summary


def plane_json(
    scenario: Scenario, axes: tuple[int, int], first: Array, second: Array
) -> dict[str, Any]:
    """A map's plane as its summary's `grid` gives it: the first and last cell centre of
    each varied joint [deg] and, on an arm of more joints, the others' start angles [deg]."""
    plane: dict[str, Any] = {
        f"{axis_name(k)}_deg": np.degrees([c[0], c[-1]]).round(6).tolist()
        for k, c in zip(axes, (first, second), strict=True)
    }
    others = [k for k in range(scenario.geometry.joints) if k not in axes]
    if others:  # only then: a map of two joints has no joint off its plane
        plane["at_start_deg"] = {
            axis_name(k): round(float(np.degrees(scenario.theta0[k])), 6) for k in others
        }
    return plane


def rows_text(axes: tuple[int, int]) -> str:
    """How a summary's `outcome_grid` is laid out: rows of joint axes[0], columns of
    axes[1]."""
    first, second = map(axis_name, axes)
    return f"{first} ascending (one row each); columns: {second} ascending"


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
        "final_theta_deg": np.degrees(split_state(result.final[i])[1]).round(4).tolist(),
        "final_distance": float(result.distance[i]),
        "smallest_W": None if k < 0 else {result.names[k]: float(result.min_W[i, k])},
    }


def _left_by_W(r: BatchResult) -> dict[str, int]:
    left = np.flatnonzero(r.outcome == CROSSED)
    names = [r.names[int(np.argmin(r.min_W[i]))] for i in left]
    return {name: names.count(name) for name in sorted(set(names))}
