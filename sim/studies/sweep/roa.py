"""The region-of-attraction map: runs from rest at every grid cell inside D(V), the traps
they end in, and the map's JSON summary (`RoaSummary`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from controller import LyapunovController
from sim.common import Array, BoolArray
from sim.errors import RunFailed
from sim.integrate.batch import integrate_or_error
from sim.integrate.batch_result import BatchResult, outcome_counts
from sim.integrate.kinematic import split_state
from sim.json_document import INLINE, OMIT_EMPTY, named
from sim.outcome import CROSSED, KINEMATIC_OUTCOMES, OUTCOMES, TRAPPED
from sim.scenario import Scenario
from sim.studies.sweep.domain import (
    DEFAULT_AXES,
    grid_axes,
    grid_configurations,
    in_domain,
    initial_state,
)
from sim.studies.sweep.grid_summary import MapGrid, OutcomeGrid
from sim.studies.sweep.header import SummaryHeader, summary_header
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


@dataclass(frozen=True)
class Spread:
    """The smallest, median and largest of some finite values.

    Attributes:
        min: The smallest [their unit].
        median: The median [their unit].
        max: The largest [their unit].
    """

    min: float
    median: float
    max: float

    @classmethod
    def of(cls, values: Array) -> Spread | None:
        """The spread of the finite `values`, to 6 decimals; None when none is finite."""
        finite = values[np.isfinite(values)]
        if finite.size == 0:
            return None
        low, median, high = finite.min(), np.median(finite), finite.max()
        return cls(*(round(float(v), 6) for v in (low, median, high)))


@dataclass(frozen=True)
class Branches:
    """Runs per kinematic outcome on each elbow branch.

    Attributes:
        up: Those starting at theta2 < 0 (elbow up).
        down: Those starting at theta2 > 0 (elbow down).
    """

    up: dict[str, int] = field(metadata=named("theta2 < 0 (elbow up)"))
    down: dict[str, int] = field(metadata=named("theta2 > 0 (elbow down)"))


@dataclass(frozen=True)
class RunEnd:
    """How one kinematic run ended.

    Attributes:
        outcome: Its outcome.
        time_to_reach: When it came within reach for good [s]; None where it did not.
        t_end: When it ended [s].
        final_theta_deg: Its joint angles at the end [deg].
        final_distance: Its end-effector's distance to the target at the end [m].
        smallest_W: The smallest avoidance function over the run, by name [m or rad];
            None on a scene without any.
    """

    outcome: str
    time_to_reach: float | None
    t_end: float
    final_theta_deg: list[float]
    final_distance: float
    smallest_W: dict[str, float] | None

    @classmethod
    def of(cls, result: BatchResult, i: int) -> RunEnd:
        """The end of run `i` of `result`."""
        ttr = result.time_to_reach[i]
        k = int(np.argmin(result.min_W[i])) if result.names else -1
        return cls(
            outcome=OUTCOMES[result.outcome[i]],
            time_to_reach=None if np.isnan(ttr) else round(float(ttr), 6),
            t_end=round(float(result.t_end[i]), 6),
            final_theta_deg=np.degrees(split_state(result.final[i])[1]).round(4).tolist(),
            final_distance=float(result.distance[i]),
            smallest_W=None if k < 0 else {result.names[k]: float(result.min_W[i, k])},
        )


@dataclass(frozen=True)
class InitialState:
    """The run of the scenario's own start, beside the map.

    Attributes:
        theta_deg: Its joint angles [deg].
        omega_deg: Its joint rates [deg/s].
        ee: Where its end effector starts: "FK(theta)".
        run: How it ended (written in place).
    """

    theta_deg: list[float]
    omega_deg: list[float]
    ee: str
    run: RunEnd = field(metadata=INLINE)


@dataclass(frozen=True)
class RoaSummary:
    """The JSON summary of a region-of-attraction map (`roa_summary`).

    Attributes:
        header: What ran and how (written in place).
        grid: The map's plane and cells.
        counts: Runs per kinematic outcome.
        branches: The same on each elbow branch.
        time_to_reach: Its spread over the runs that reached [s]; None if none did.
        settled_early: Runs stopped once settled at the target.
        traps: Where the trapped runs end, most frequent first.
        crossed_by_W: Runs that left D(V), by the avoidance function that reached 0.
        initial_state: The run of the scenario's own start.
        outcome_grid: The outcome of every cell, a letter each.
        failed_chunks: The chunks of starts that raised; left out when none did.
    """

    header: SummaryHeader = field(metadata=INLINE)
    grid: MapGrid
    counts: dict[str, int]
    branches: Branches
    time_to_reach: Spread | None
    settled_early: int
    traps: list[Trap]
    crossed_by_W: dict[str, int]
    initial_state: InitialState
    outcome_grid: OutcomeGrid
    failed_chunks: tuple[FailedChunk, ...] = field(default=(), metadata=OMIT_EMPTY)


def roa_summary(m: RoaMap) -> RoaSummary:
    """The JSON summary of a map: counts per outcome and branch, traps, the grid itself,
    and `failed_chunks` (starts and error) when a chunk raised."""
    r, s = m.result, m.scenario
    q = m.configurations()
    rest = ", ".join(["0"] * s.geometry.joints)
    points = f"cell centres, at rest: x = (FK(q), q, {rest})"
    return RoaSummary(
        header=summary_header(s, "roa", r.options),
        grid=MapGrid.of(s, m.axes, m.first, m.second, m.inside, points),
        counts=r.counts(),
        branches=Branches(
            up=outcome_counts(r.outcome[q[:, 1] < 0]), down=outcome_counts(r.outcome[q[:, 1] > 0])
        ),
        time_to_reach=Spread.of(r.time_to_reach),
        settled_early=int(r.settled.sum()),
        traps=m.traps(),
        crossed_by_W=_left_by_W(r),
        initial_state=InitialState(
            theta_deg=np.degrees(s.theta0).round(6).tolist(),
            omega_deg=np.degrees(s.omega0).round(6).tolist(),
            ee="FK(theta)",
            run=RunEnd.of(m.own, 0),
        ),
        outcome_grid=OutcomeGrid.of(m.outcome_grid(), m.axes, KINEMATIC_OUTCOMES),
        failed_chunks=m.errors,
    )


def _left_by_W(r: BatchResult) -> dict[str, int]:
    left = np.flatnonzero(r.outcome == CROSSED)
    names = [r.names[int(np.argmin(r.min_W[i]))] for i in left]
    return {name: names.count(name) for name in sorted(set(names))}
