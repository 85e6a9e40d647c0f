"""Physics maps: the region-of-attraction grid run on MuJoCo, one dynamic run a cell.

Each inside cell of the kinematic map (`sim.studies.sweep.roa`) starts at rest on the
thick, massive arm and runs the closed loop to t_final, judged in one outcome by the
runner the stress sweeps share (`sim.studies.judged_runs`: reached, trapped, moving, contact,
saturated, crossed or failed). The results are gathered in cell order, so the summary
does not depend on who ran it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from sim.common import Array, BoolArray
from sim.outcome import LETTERS, OUTCOMES, REST_SPEED, legend
from sim.outputs.report import project_path, versions
from sim.scenario import Scenario
from sim.studies.judged_runs import (
    JUDGED,
    Cell,
    CellRun,
    law_note_counts,
    run_cells,
    transitions,
)
from sim.studies.sweep.domain import DEFAULT_AXES, grid_configurations
from sim.studies.sweep.options import Progress
from sim.studies.sweep.roa import RoaMap, plane_json, roa_grid, rows_text


@dataclass(frozen=True)
class PhysicsMap:
    """Outcomes of MuJoCo runs from rest on the map's grid.

    Attributes:
        scenario: What was run.
        axes: The two joints varied (0-based), the others at the scenario's start.
        first: Grid axis of joint axes[0] (n1,) [rad].
        second: Grid axis of joint axes[1] (n2,) [rad].
        inside: Which cells are inside the domain (n1, n2).
        t_final: End of every run [s].
        tolerance: Distance to the target that counts as reached [m].
        runs: One summary per inside cell, row-major (first, second) order.
    """

    scenario: Scenario
    axes: tuple[int, int]
    first: Array
    second: Array
    inside: BoolArray
    t_final: float
    tolerance: float
    runs: list[CellRun]

    def outcome_grid(self) -> np.ndarray:
        """Outcome index per cell (n1, n2) into `OUTCOMES`; -1 outside the domain."""
        grid = np.full(self.inside.shape, -1, dtype=np.int8)
        grid[self.inside] = [OUTCOMES.index(r.outcome) for r in self.runs]
        return grid

    def counts(self) -> dict[str, int]:
        """Runs per outcome, every outcome listed."""
        found = [r.outcome for r in self.runs]
        return {o: found.count(o) for o in OUTCOMES}

    def configurations(self) -> Array:
        """Configurations of the inside cells (m, n), in the order of `runs` [rad]."""
        grid = grid_configurations(self.scenario, self.first, self.second, self.axes)
        return grid[self.inside.ravel()]


def physics_map(
    scenario: Scenario,
    grid: int,
    t_final: float,
    tolerance: float,
    workers: int | None = None,
    progress: Progress | None = None,
    scheduler: str | None = None,
    axes: tuple[int, int] = DEFAULT_AXES,
) -> PhysicsMap:
    """Run every inside cell of the map's grid on MuJoCo.

    Args:
        scenario: The scenario (its variant decides the domain and the law).
        grid: Cells per axis.
        t_final: End of every run [s].
        tolerance: Distance to the target that counts as reached [m].
        workers: Local worker processes (default: the machine's cores; 1: this one).
        progress: Called with the number of cells just finished.
        scheduler: Address of a Dask scheduler (tcp://HOST:PORT) to run the chunks on.
        axes: The two joints the map varies (0-based), the others at the start.

    Returns:
        The map, the same whoever ran it.
    """
    first, second, inside = roa_grid(scenario, grid, axes)
    m = PhysicsMap(scenario, axes, first, second, inside, t_final, tolerance, [])
    cells = [Cell(tuple(map(float, q))) for q in m.configurations()]
    runs = run_cells(scenario, cells, t_final, tolerance, workers, scheduler, progress)
    return replace(m, runs=runs)


def physics_summary(m: PhysicsMap, kinematic: RoaMap | None = None) -> dict[str, Any]:
    """The JSON summary: counts, first contacts, crossings, and the verdicts of the
    kinematic map of the same grid against the physics map's, cell by cell."""
    s, runs = m.scenario, m.runs
    grid = m.outcome_grid()
    pairs: dict[str, int] = {}
    crossed: dict[str, int] = {}
    for r in runs:
        if r.first_contact is not None:
            pairs[r.first_contact.pair] = pairs.get(r.first_contact.pair, 0) + 1
        if r.outcome == "crossed":
            name = (r.stop.function if r.stop else None) or "?"
            crossed[name] = crossed.get(name, 0) + 1
    contact_times = [r.first_contact.t for r in runs if r.first_contact is not None]
    summary: dict[str, Any] = {
        "kind": "physics",
        "scenario": s.name,
        "source": project_path(s.source),
        "avoidance": s.variant,
        "law": s.law_description(),
        "t_final": m.t_final,
        "physics": {"dt": s.dt, "integrator": "euler", "gravity": s.gravity},
        "criteria": {
            "reach_tolerance": m.tolerance,
            "rest_speed": REST_SPEED,
            "judged": JUDGED,
        },
        "grid": {
            **plane_json(s, m.axes, m.first, m.second),
            "cells": list(grid.shape),
            "inside": int(m.inside.sum()),
        },
        "counts": m.counts(),
        "first_contact_pairs": dict(sorted(pairs.items())),
        "first_contact_t": (
            {"min": min(contact_times), "max": max(contact_times)} if contact_times else None
        ),
        "crossed_by_W": dict(sorted(crossed.items())),
        "cells_with_law_notes": law_note_counts(runs),
        # How near its nearest obstacle or margin each outcome's starts are [m or rad].
        "initial_min_W_median": {
            o: float(np.median(near))
            for o in OUTCOMES
            if (
                near := [
                    r.initial_min_W for r in runs if r.outcome == o and r.initial_min_W is not None
                ]
            )
        },
        "errors": [{"cell": i, "error": r.error} for i, r in enumerate(runs) if r.error],
        "outcome_grid": {
            "legend": legend() | {".": "outside D(V)"},
            "rows": rows_text(m.axes),
            "cells": [
                "".join("." if v < 0 else LETTERS[OUTCOMES[v]] for v in row) for row in grid
            ],
        },
        "versions": versions(),
    }
    if kinematic is not None:
        summary["kinematic_to_physics"] = transitions(kinematic.result.outcome_names(), runs)
        summary["kinematic_counts"] = kinematic.result.counts()
    return summary
