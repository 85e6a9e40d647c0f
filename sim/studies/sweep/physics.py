"""Physics maps: the region-of-attraction grid run on MuJoCo, one dynamic run a cell.

Each inside cell of the kinematic map (`sim.studies.sweep.roa`) starts at rest on the
thick, massive arm and runs the closed loop (`sim.physics.loop.simulate_dynamic`, the
compiled loop) to t_final. Each run ends in one outcome:

- `contact`: an arm geom touched an obstacle (first contact: time, pair, depth), at the
  start already if the thick link sits in a wall there; a stop after it is recorded too;
- `crossed`: a W_i reached 0 in discrete time, with no contact before (which, and when);
- `failed`: MuJoCo warned or the state turned non-finite;
- otherwise, at t_final: `reached` (within the tolerance, as the stress runs judge),
  `trapped` (at rest elsewhere: |w_j| below `REST_SPEED`) or `moving`.

Cells run in chunks on local worker processes or a Dask cluster (`map_ordered`, the
runner the stress sweeps use); the results are gathered in cell order, so the summary
does not depend on who ran it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from controller import forward_kinematics
from sim.common import MODELS_DIR, Array, BoolArray
from sim.errors import InitialContact, ModelError
from sim.outputs.report import project_path, versions
from sim.physics.loop import DynamicOptions, simulate_dynamic
from sim.scenario import Scenario, parse_scenario
from sim.studies.parallel import map_ordered
from sim.studies.sweep.domain import grid_configurations
from sim.studies.sweep.options import Progress
from sim.studies.sweep.roa import RoaMap, roa_grid

OUTCOMES = ("reached", "trapped", "moving", "contact", "crossed", "failed")
REST_SPEED = 1e-3  # [rad/s]: the kinematic map's rest criterion, `BatchOptions.rest_speed`
CHUNK = 16  # cells a worker runs before it reports back (the progress bar's step)


@dataclass(frozen=True)
class PhysicsMap:
    """Outcomes of MuJoCo runs from rest on the map's grid.

    Attributes:
        scenario: What was run.
        theta1: Grid axis (n1,) [rad].
        theta2: Grid axis (n2,) [rad].
        inside: Which cells are inside the domain (n1, n2).
        t_final: End of every run [s].
        tolerance: Distance to the target that counts as reached [m].
        runs: One summary per inside cell, row-major (theta1, theta2) order.
    """

    scenario: Scenario
    theta1: Array
    theta2: Array
    inside: BoolArray
    t_final: float
    tolerance: float
    runs: list[dict[str, Any]]

    def outcome_grid(self) -> np.ndarray:
        """Outcome index per cell (n1, n2) into `OUTCOMES`; -1 outside the domain."""
        grid = np.full(self.inside.shape, -1, dtype=np.int8)
        grid[self.inside] = [OUTCOMES.index(r["outcome"]) for r in self.runs]
        return grid

    def counts(self) -> dict[str, int]:
        """Runs per outcome, every outcome listed."""
        found = [r["outcome"] for r in self.runs]
        return {o: found.count(o) for o in OUTCOMES}


def at_rest(scenario: Scenario, q: Sequence[float]) -> Scenario:
    """`scenario` starting at rest at joint angles q [rad], x1, x2 = FK(q)."""
    theta = (float(q[0]), float(q[1]))
    return replace(
        scenario,
        theta0=theta,
        theta0_deg=(math.degrees(theta[0]), math.degrees(theta[1])),
        omega0=(0.0, 0.0),
        omega0_deg=(0.0, 0.0),
        ee0=None,
    )


def run_cell(scenario: Scenario, t_final: float, tolerance: float) -> dict[str, Any]:
    """One MuJoCo run of `scenario` and its outcome (see the module docstring)."""
    controller = scenario.controller()
    q0 = np.array(scenario.theta0)
    nearest = float(
        np.min(controller.avoidance_values(forward_kinematics(scenario.geometry, q0), q0))
    )
    try:
        tr = simulate_dynamic(scenario, controller, t_final, DynamicOptions(dt=scenario.dt))
    except InitialContact as touching:
        first = {"t": 0.0, "pair": f"{touching.geom1}|{touching.geom2}", "depth": touching.depth}
        return {
            "outcome": "contact",
            "first_contact": first,
            "final_distance": None,
            "initial_min_W": nearest,
            "steps": 0,
        }
    distance = float(tr.distance((scenario.target.x, scenario.target.y))[-1])
    steps = round(float(tr.t[-1]) / scenario.dt)  # the physics steps the run took
    out: dict[str, Any] = {"final_distance": distance, "initial_min_W": nearest, "steps": steps}
    if tr.contact_episodes:  # the first contact decides, even if a stop follows it
        episode = tr.contact_episodes[0]
        pair = f"{episode.geom1}|{episode.geom2}"
        out["outcome"] = "contact"
        out["first_contact"] = {"t": episode.start, "pair": pair, "depth": episode.max_depth}
    if tr.stop is not None:
        out.setdefault("outcome", "crossed" if tr.stop.left_domain else "failed")
        out["stop"] = {"kind": tr.stop.kind, "t": round(tr.stop.time, 9)}
        if tr.stop.function is not None:
            out["stop"]["function"] = tr.stop.function
    if "outcome" not in out:
        rest = bool(np.all(np.abs(tr.w[-1]) < REST_SPEED))
        out["outcome"] = "reached" if distance < tolerance else "trapped" if rest else "moving"
    return out


@dataclass(frozen=True)
class Chunk:
    """Cells of one scenario to run in one process, as plain data.

    Attributes:
        document: `Scenario.resolved()`.
        source: Where the scenario came from (relative paths resolve beside it).
        cells: Joint angles of each start at rest [rad].
        t_final: End of every run [s].
        tolerance: Distance to the target that counts as reached [m].
    """

    document: dict[str, Any]
    source: str
    cells: tuple[tuple[float, float], ...]
    t_final: float
    tolerance: float


def run_chunk(chunk: Chunk) -> list[dict[str, Any]]:
    """The runs of a chunk's cells, in order; a cell MuJoCo fails on is `failed`, with the
    error, and the others are kept."""
    scenario = parse_scenario(chunk.document, MODELS_DIR.parent / chunk.source)
    runs = []
    for q in chunk.cells:
        try:
            runs.append(run_cell(at_rest(scenario, q), chunk.t_final, chunk.tolerance))
        except ModelError as err:
            runs.append({"outcome": "failed", "error": str(err), "final_distance": None})
    return runs


def physics_map(
    scenario: Scenario,
    grid: int,
    t_final: float,
    tolerance: float,
    workers: int | None = None,
    progress: Progress | None = None,
    scheduler: str | None = None,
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

    Returns:
        The map, the same whoever ran it.
    """
    theta1, theta2, inside = roa_grid(scenario, grid)
    cells = [(float(a), float(b)) for a, b in grid_configurations(theta1, theta2)[inside.ravel()]]
    document, source = scenario.resolved(), str(scenario.source)
    chunks = [
        Chunk(document, source, tuple(cells[i : i + CHUNK]), t_final, tolerance)
        for i in range(0, len(cells), CHUNK)
    ]
    tick = progress or (lambda _n: None)
    results = map_ordered(run_chunk, chunks, workers, scheduler, lambda c: tick(len(c.cells)))
    runs = [run for chunk in results for run in chunk]
    return PhysicsMap(scenario, theta1, theta2, inside, t_final, tolerance, runs)


# One letter per outcome for the grid of the summary, as the kinematic map's "RTMLF".
LETTERS = "RTMCXF"


def physics_summary(m: PhysicsMap, kinematic: RoaMap | None = None) -> dict[str, Any]:
    """The JSON summary: counts, first contacts, crossings, and the verdicts of the
    kinematic map of the same grid against the physics map's, cell by cell."""
    s, runs = m.scenario, m.runs
    grid = m.outcome_grid()
    pairs: dict[str, int] = {}
    crossed: dict[str, int] = {}
    for r in runs:
        if "first_contact" in r:
            pair = r["first_contact"]["pair"]
            pairs[pair] = pairs.get(pair, 0) + 1
        if r["outcome"] == "crossed":
            name = r["stop"].get("function", "?")
            crossed[name] = crossed.get(name, 0) + 1
    contact_times = [r["first_contact"]["t"] for r in runs if "first_contact" in r]
    summary: dict[str, Any] = {
        "kind": "physics",
        "scenario": s.name,
        "source": project_path(s.source),
        "avoidance": s.variant,
        "t_final": m.t_final,
        "physics": {"dt": s.dt, "integrator": "euler", "gravity": s.gravity},
        "criteria": {
            "reach_tolerance": m.tolerance,
            "rest_speed": REST_SPEED,
            "judged": "contact: an arm geom touched an obstacle (first contact decides); "
            "crossed: a W_i <= 0 at a step; failed: MuJoCo warned or non-finite; else at "
            "t_final: reached within reach_tolerance, trapped at rest, else moving",
        },
        "grid": {
            "theta1_deg": np.degrees([m.theta1[0], m.theta1[-1]]).round(6).tolist(),
            "theta2_deg": np.degrees([m.theta2[0], m.theta2[-1]]).round(6).tolist(),
            "cells": list(grid.shape),
            "inside": int(m.inside.sum()),
        },
        "counts": m.counts(),
        "first_contact_pairs": dict(sorted(pairs.items())),
        "first_contact_t": (
            {"min": min(contact_times), "max": max(contact_times)} if contact_times else None
        ),
        "crossed_by_W": dict(sorted(crossed.items())),
        # How near its nearest obstacle or margin each outcome's starts are [m or rad].
        "initial_min_W_median": {
            o: float(np.median(near))
            for o in OUTCOMES
            if (
                near := [
                    r["initial_min_W"] for r in runs if r["outcome"] == o and "initial_min_W" in r
                ]
            )
        },
        "errors": [{"cell": i, "error": r["error"]} for i, r in enumerate(runs) if "error" in r],
        "outcome_grid": {
            "legend": dict(zip(LETTERS, OUTCOMES, strict=True)) | {".": "outside D(V)"},
            "rows": "theta1 ascending (one row each); columns: theta2 ascending",
            "cells": ["".join("." if v < 0 else LETTERS[v] for v in row) for row in grid],
        },
        "versions": versions(),
    }
    if kinematic is not None:
        verdicts: dict[str, int] = {}
        for k, p in zip(kinematic.result.outcome_names(), runs, strict=True):
            key = f"{k} -> {p['outcome']}"
            verdicts[key] = verdicts.get(key, 0) + 1
        summary["kinematic_to_physics"] = dict(sorted(verdicts.items()))
        summary["kinematic_counts"] = kinematic.result.counts()
    return summary
