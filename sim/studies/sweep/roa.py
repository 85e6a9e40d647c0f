"""The region-of-attraction map: runs from rest at every grid cell inside D(V), the traps
they end in, and the map's JSON summary (`RoaSummary`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from controller import LyapunovController
from sim.choices import Array
from sim.errors import RunFailed
from sim.integrate.batch import integrate_or_error
from sim.integrate.batch_result import BatchResult, outcome_counts
from sim.integrate.kinematic import split_state
from sim.json_document import INLINE, OMIT_EMPTY, named
from sim.outcome import CROSSED, KINEMATIC_OUTCOMES, OUTCOMES, TRAPPED
from sim.studies.sweep.domain import (
    initial_state,
)
from sim.studies.sweep.grid_summary import MapGrid, OutcomeGrid
from sim.studies.sweep.header import SummaryHeader, summary_header
from sim.studies.sweep.options import Progress
from sim.studies.sweep.plan import MapPlan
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
        plan: The map's cells and options (`sim.studies.sweep.plan`).
        result: The runs of the inside cells, in the order of `plan.starts`.
        own: The run of the scenario's own initial state.
        errors: Chunks that raised; their starts are `failed`, the others kept.
    """

    plan: MapPlan
    result: BatchResult
    own: BatchResult
    errors: tuple[FailedChunk, ...] = ()

    def outcome_grid(self) -> NDArray[np.int8]:
        """Outcome index per cell (n1, n2); -1 outside the domain."""
        grid = np.full(self.plan.inside.shape, -1, dtype=np.int8)
        grid[self.plan.inside] = self.result.outcome
        return grid

    def time_grid(self) -> Array:
        """Time to reach per cell (n1, n2); NaN where not reached or outside [s]."""
        grid = np.full(self.plan.inside.shape, np.nan)
        grid[self.plan.inside] = self.result.time_to_reach
        return grid

    def traps(self) -> list[Trap]:
        """Where the trapped runs end, most frequent first (`trap_sites`)."""
        return trap_sites(self.result, self.plan.scenario.controller())


def roa_map(
    plan: MapPlan,
    progress: Progress | None = None,
    workers: int | None = 1,
    scheduler: str | None = None,
) -> RoaMap:
    """Integrate from rest at every inside cell of the plan, and from the scenario's start.

    Args:
        plan: The map's cells and options (`map_plan`).
        progress: Called with the number of runs just finished.
        workers: Local worker processes, each integrating `CHUNK` starts at a time; 1
            (the default) runs here, the law using every core.
        scheduler: Address of a Dask scheduler (tcp://HOST:PORT) to run the chunks on.

    Returns:
        The map, the same whoever ran it.
    """
    s = plan.scenario
    result, errors = integrate_starts(s, plan.starts, plan.options, progress, workers, scheduler)
    own = integrate_or_error(s.control_law(), initial_state(s)[None], plan.batch, progress)
    if isinstance(own, str):
        raise RunFailed(f"{s.name}: the run from the scenario's own start failed: {own}")
    return RoaMap(plan, result, own, errors)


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
class ScenarioStart:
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
    initial_state: ScenarioStart
    outcome_grid: OutcomeGrid
    failed_chunks: tuple[FailedChunk, ...] = field(default=(), metadata=OMIT_EMPTY)


def roa_summary(m: RoaMap) -> RoaSummary:
    """The JSON summary of a map: counts per outcome and branch, traps, the grid itself,
    and `failed_chunks` (starts and error) when a chunk raised."""
    r, s, q = m.result, m.plan.scenario, m.plan.starts
    rest = ", ".join(["0"] * s.geometry.joints)
    points = f"cell centres, at rest: x = (FK(q), q, {rest})"
    return RoaSummary(
        header=summary_header(s, "roa", m.plan.batch),
        grid=MapGrid.of(m.plan, points),
        counts=r.counts(),
        branches=Branches(
            up=outcome_counts(r.outcome[q[:, 1] < 0]), down=outcome_counts(r.outcome[q[:, 1] > 0])
        ),
        time_to_reach=Spread.of(r.time_to_reach),
        settled_early=int(r.settled.sum()),
        traps=m.traps(),
        crossed_by_W=_left_by_W(r),
        initial_state=ScenarioStart(
            theta_deg=np.degrees(s.theta0).round(6).tolist(),
            omega_deg=np.degrees(s.omega0).round(6).tolist(),
            ee="FK(theta)",
            run=RunEnd.of(m.own, 0),
        ),
        outcome_grid=OutcomeGrid.of(m.outcome_grid(), m.plan.axes, KINEMATIC_OUTCOMES),
        failed_chunks=m.errors,
    )


def _left_by_W(r: BatchResult) -> dict[str, int]:
    left = np.flatnonzero(r.outcome == CROSSED)
    names = [r.names[int(np.argmin(r.min_W[i]))] for i in left]
    return {name: names.count(name) for name in sorted(set(names))}
