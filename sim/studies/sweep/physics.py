"""Physics maps: the region-of-attraction grid run on MuJoCo, one dynamic run a cell.

Each inside cell of the kinematic map (`sim.studies.sweep.roa`) starts at rest on the
thick, massive arm and runs the closed loop to t_final, judged in one outcome by the
runner the stress sweeps share (`sim.studies.judged_runs`: reached, trapped, moving, contact,
saturated, crossed or failed). The results are gathered in cell order, so the summary
(`PhysicsMapSummary`) does not depend on who ran it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sim.json_document import INLINE, OMIT_NONE
from sim.outcome import OUTCOMES, REST_SPEED
from sim.outputs.report import PhysicsSettings, versions
from sim.studies.judged_runs import (
    JUDGED,
    Cell,
    CellRun,
    law_note_counts,
    outcome_counts,
    run_cells,
    transitions,
)
from sim.studies.sweep.grid_summary import MapGrid, OutcomeGrid
from sim.studies.sweep.header import Subject
from sim.studies.sweep.options import Progress
from sim.studies.sweep.plan import MapPlan
from sim.studies.sweep.roa import RoaMap


@dataclass(frozen=True)
class PhysicsMap:
    """Outcomes of MuJoCo runs from rest on the map's grid.

    Attributes:
        plan: The map's cells and options (`sim.studies.sweep.plan`); every run ends at
            `plan.batch.t_final` [s] and reaches within `plan.options.tolerance` [m].
        runs: One summary per inside cell, in the order of `plan.starts`.
    """

    plan: MapPlan
    runs: list[CellRun]

    def outcome_grid(self) -> np.ndarray:
        """Outcome index per cell (n1, n2) into `OUTCOMES`; -1 outside the domain."""
        grid = np.full(self.plan.inside.shape, -1, dtype=np.int8)
        grid[self.plan.inside] = [OUTCOMES.index(r.outcome) for r in self.runs]
        return grid

    def counts(self) -> dict[str, int]:
        """Runs per outcome, every outcome listed."""
        return outcome_counts(self.runs)


def physics_map(
    plan: MapPlan,
    workers: int | None = None,
    progress: Progress | None = None,
    scheduler: str | None = None,
) -> PhysicsMap:
    """Run every inside cell of the map's plan on MuJoCo, to the plan's end time.

    Args:
        plan: The map's cells and options (`map_plan`).
        workers: Local worker processes (default: the machine's cores; 1: this one).
        progress: Called with the number of cells just finished.
        scheduler: Address of a Dask scheduler (tcp://HOST:PORT) to run the chunks on.

    Returns:
        The map, the same whoever ran it.
    """
    cells = [Cell(tuple(map(float, q))) for q in plan.starts]
    t_final, tolerance = plan.batch.t_final, plan.options.tolerance
    runs = run_cells(plan.scenario, cells, t_final, tolerance, workers, scheduler, progress)
    return PhysicsMap(plan, runs)


@dataclass(frozen=True)
class PhysicsCriteria:
    """How a MuJoCo run of a physics map is judged.

    Attributes:
        reach_tolerance: Distance to the target that counts as reached [m].
        rest_speed: Joint speed below which the arm is at rest [rad/s].
        judged: The rule, in words (`sim.studies.judged_runs.JUDGED`).
    """

    reach_tolerance: float
    rest_speed: float
    judged: str


@dataclass(frozen=True)
class Span:
    """The smallest and largest of some values.

    Attributes:
        min: The smallest [their unit].
        max: The largest [their unit].
    """

    min: float
    max: float


@dataclass(frozen=True)
class CellError:
    """A cell whose run MuJoCo or the law refused (then `failed`).

    Attributes:
        cell: Its index among the inside cells, in the order of the runs.
        error: Why, in one line.
    """

    cell: int
    error: str


@dataclass(frozen=True)
class PhysicsMapSummary:
    """The JSON summary of a physics map (`physics_summary`).

    Attributes:
        subject: The kind ("physics"), scenario and law (written in place).
        t_final: End of every run [s].
        physics: How the runs step.
        criteria: How a run is judged.
        grid: The map's plane and cells.
        counts: Runs per outcome, every outcome listed.
        first_contact_pairs: Runs per "ARM_GEOM|OBSTACLE_GEOM" pair of their first contact.
        first_contact_t: When the first contacts began [s]; None without any.
        crossed_by_W: Runs that crossed a barrier, by the function that reached 0.
        cells_with_law_notes: Runs whose law gave something up, per kind of note.
        initial_min_W_median: Per outcome that happened, the median smallest W_i at the
            start of its runs: how near its nearest obstacle or margin each outcome's
            starts are [m or rad].
        errors: The cells MuJoCo or the law refused.
        outcome_grid: The outcome of every cell, a letter each.
        versions: Versions that decide the numbers, by package.
        kinematic_to_physics: "KINEMATIC -> PHYSICS" outcome pairs of the same cells,
            counted; left out without the kinematic map.
        kinematic_counts: The kinematic map's runs per outcome; left out without it.
    """

    subject: Subject = field(metadata=INLINE)
    t_final: float
    physics: PhysicsSettings
    criteria: PhysicsCriteria
    grid: MapGrid
    counts: dict[str, int]
    first_contact_pairs: dict[str, int]
    first_contact_t: Span | None
    crossed_by_W: dict[str, int]
    cells_with_law_notes: dict[str, int]
    initial_min_W_median: dict[str, float]
    errors: list[CellError]
    outcome_grid: OutcomeGrid
    versions: dict[str, str]
    kinematic_to_physics: dict[str, int] | None = field(default=None, metadata=OMIT_NONE)
    kinematic_counts: dict[str, int] | None = field(default=None, metadata=OMIT_NONE)


def physics_summary(m: PhysicsMap, kinematic: RoaMap | None = None) -> PhysicsMapSummary:
    """The JSON summary: counts, first contacts, crossings, and the verdicts of the
    kinematic map of the same grid against the physics map's, cell by cell."""
    plan, runs = m.plan, m.runs
    s = plan.scenario
    pairs: dict[str, int] = {}
    crossed: dict[str, int] = {}
    for r in runs:
        if r.first_contact is not None:
            pairs[r.first_contact.pair] = pairs.get(r.first_contact.pair, 0) + 1
        if r.outcome == "crossed":
            name = (r.stop.function if r.stop else None) or "?"
            crossed[name] = crossed.get(name, 0) + 1
    contact_times = [r.first_contact.t for r in runs if r.first_contact is not None]
    nearest = {
        o: [r.initial_min_W for r in runs if r.outcome == o and r.initial_min_W is not None]
        for o in OUTCOMES
    }
    return PhysicsMapSummary(
        subject=Subject.of(s, "physics"),
        t_final=plan.batch.t_final,
        physics=PhysicsSettings(s.dt, "euler", s.gravity),
        criteria=PhysicsCriteria(plan.options.tolerance, REST_SPEED, JUDGED),
        grid=MapGrid.of(plan),
        counts=m.counts(),
        first_contact_pairs=dict(sorted(pairs.items())),
        first_contact_t=Span(min(contact_times), max(contact_times)) if contact_times else None,
        crossed_by_W=dict(sorted(crossed.items())),
        cells_with_law_notes=law_note_counts(runs),
        initial_min_W_median={o: float(np.median(v)) for o, v in nearest.items() if v},
        errors=[CellError(i, r.error) for i, r in enumerate(runs) if r.error],
        outcome_grid=OutcomeGrid.of(m.outcome_grid(), plan.axes, OUTCOMES),
        versions=versions(),
        kinematic_to_physics=(
            None if kinematic is None else transitions(kinematic.result.outcome_names(), runs)
        ),
        kinematic_counts=None if kinematic is None else kinematic.result.counts(),
    )
