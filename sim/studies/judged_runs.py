"""Judged runs: one MuJoCo run from a start under a stress, ended in one outcome, and
many of them in chunks on local worker processes or a Dask cluster.

The physics maps (every cell of the map's grid, ideal loop), the stress ladders (the
scenario's own start, one stress axis at a time) and the stress grids (stress axes
crossed, over a sample of starts) are all lists of `Cell`s run here. Each run is the
compiled closed loop (`sim.physics.loop.simulate_dynamic`) to t_final, and ends in one
of the project's outcomes, by its priority rule (`sim.outcome`): the first contact
decides (at the start already if the thick link sits in a wall there; a stop after it is
recorded too); a stop that is not a crossing is `failed`, as is a run MuJoCo refused.

Cells are gathered in order, so the results do not depend on who ran them.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from controller import forward_kinematics
from controller.laws.cbf import QpError
from sim.errors import InitialContact, ModelError
from sim.folders import MODELS_DIR
from sim.json_document import OMIT_NONE, JsonObject
from sim.outcome import OUTCOMES, Outcome
from sim.outputs.report import LawNote, Summary
from sim.physics.loop import DynamicOptions, simulate_dynamic
from sim.physics.stress import Stress
from sim.scenario import Scenario, parse_scenario
from sim.stop import Stop
from sim.studies.parallel import map_ordered

IDEAL = Stress()  # the loop as the paper has it: no limit, exact model, no noise
CHUNK = 16  # cells a worker runs before it reports back (the progress bar's step)
JUDGED = (
    "contact: an arm geom touched an obstacle (first contact decides); failed: MuJoCo "
    "warned, refused or went non-finite; saturated: a torque limit was hit and the run "
    "crossed a barrier or did not reach; crossed: a W_i <= 0 at a step; else at t_final: "
    "reached within reach_tolerance, trapped at rest, else moving"
)


@dataclass(frozen=True)
class Cell:
    """One run to make: where it starts and what the loop suffers.

    Attributes:
        q: Joint angles at the start [rad].
        w: Joint rates at the start [rad/s]; None: at rest.
        stress: Torque limits, model mismatch, noise, control rate of the run.
    """

    q: tuple[float, ...]
    w: tuple[float, ...] | None = None
    stress: Stress = IDEAL

    @property
    def rates(self) -> tuple[float, ...]:
        """The joint rates at the start: `w`, or zeros at rest [rad/s]."""
        return self.w if self.w is not None else (0.0,) * len(self.q)


def starting_at(scenario: Scenario, q: Sequence[float], w: Sequence[float]) -> Scenario:
    """`scenario` starting at joint angles q [rad] and rates w [rad/s], x = FK(q)."""
    theta, omega = tuple(float(v) for v in q), tuple(float(v) for v in w)
    return replace(
        scenario,
        theta0=theta,
        theta0_deg=tuple(math.degrees(v) for v in theta),
        omega0=omega,
        omega0_deg=tuple(math.degrees(v) for v in omega),
        ee0=None,
    )


def own_cell(scenario: Scenario, stress: Stress = IDEAL) -> Cell:
    """The cell of the scenario's own start."""
    return Cell(scenario.theta0, scenario.omega0, stress)


@dataclass(frozen=True)
class FirstContact:
    """The first contact of a run.

    Attributes:
        t: When it began [s].
        pair: "ARM_GEOM|OBSTACLE_GEOM".
        depth: Its deepest penetration [m].
    """

    t: float
    pair: str
    depth: float


@dataclass(frozen=True)
class CellRun:
    """One judged MuJoCo run (module docstring), as the summaries write it: the fields it
    has, none that it lacks (a run MuJoCo refused has no distance, clearance, torques...).

    Attributes:
        outcome: How it ended (`sim.outcome.OUTCOMES`).
        final_distance: End-effector distance to the target at the end [m]; None when
            the run could not start.
        initial_min_W: The smallest W_i at the start [m or rad]; None when MuJoCo refused.
        steps: Physics steps taken.
        time_to_reach: Per tolerance ("0.05"), the time the distance stays within it [s].
        min_clearance: Smallest signed distance over every arm-obstacle pair [m].
        contact_count: Contact records (one per step and pair).
        saturated_steps: Steps at which a motor could not give the torque asked for.
        max_abs_torque: Largest |tau| of each motor [N m], None if none was applied.
        first_contact: The first contact, if any.
        stop: Why the run stopped early, if it did.
        law_notes: What the law gave up, by note; None when it gave up nothing.
        error: Why MuJoCo or the law refused the run (then `failed`).
    """

    outcome: Outcome
    final_distance: float | None = field(metadata=OMIT_NONE)
    initial_min_W: float | None = field(default=None, metadata=OMIT_NONE)
    steps: int = 0
    time_to_reach: dict[str, float | None] | None = field(default=None, metadata=OMIT_NONE)
    min_clearance: float | None = field(default=None, metadata=OMIT_NONE)
    contact_count: int | None = field(default=None, metadata=OMIT_NONE)
    saturated_steps: int | None = field(default=None, metadata=OMIT_NONE)
    max_abs_torque: list[float] | None = field(default=None, metadata=OMIT_NONE)
    first_contact: FirstContact | None = field(default=None, metadata=OMIT_NONE)
    stop: Stop | None = field(default=None, metadata=OMIT_NONE)
    law_notes: dict[str, LawNote] | None = field(default=None, metadata=OMIT_NONE)
    error: str | None = field(default=None, metadata=OMIT_NONE)


def run_cell(
    scenario: Scenario, t_final: float, tolerance: float, stress: Stress = IDEAL
) -> CellRun:
    """One MuJoCo run of `scenario` from its start, and its outcome (module docstring)."""
    controller = scenario.controller()
    q0 = np.array(scenario.theta0)
    nearest = float(
        np.min(controller.avoidance_values(forward_kinematics(scenario.geometry, q0), q0))
    )
    options = DynamicOptions(dt=scenario.dt, stress=stress)
    try:
        tr = simulate_dynamic(scenario, scenario.control_law(), t_final, options)
    except InitialContact as touching:
        pair = f"{touching.geom1}|{touching.geom2}"
        return CellRun(
            "contact", None, nearest, first_contact=FirstContact(0.0, pair, touching.depth)
        )
    summary = Summary.of(tr, (scenario.target.x, scenario.target.y), tolerance)
    physics = summary.physics
    assert physics is not None  # a dynamic run
    first = None
    if tr.contact_episodes:  # the first contact decides, even if a stop follows it
        episode = tr.contact_episodes[0]
        pair = f"{episode.geom1}|{episode.geom2}"
        first = FirstContact(episode.start, pair, episode.max_depth)
    return CellRun(
        outcome=summary.verdict.outcome,
        final_distance=summary.final.distance,
        initial_min_W=nearest,
        steps=round(float(tr.t[-1]) / scenario.dt),
        time_to_reach=summary.time_to_reach,
        min_clearance=min(physics.min_clearance.values(), default=None),
        contact_count=len(physics.contacts),
        saturated_steps=physics.saturated_steps,
        max_abs_torque=physics.max_abs_torque,
        first_contact=first,
        stop=tr.stop,
        law_notes=physics.law_notes or None,
    )


def transitions(kinematic: Sequence[str], runs: Sequence[CellRun]) -> dict[str, int]:
    """How often each kinematic outcome became each physics outcome for the same starts,
    as "KINEMATIC -> PHYSICS": count, sorted by key."""
    found = Counter(f"{k} -> {r.outcome}" for k, r in zip(kinematic, runs, strict=True))
    return dict(sorted(found.items()))


def outcome_counts(runs: Iterable[CellRun]) -> dict[str, int]:
    """Runs per outcome, every outcome of `sim.outcome.OUTCOMES` listed in its order."""
    found = Counter(r.outcome for r in runs)
    return {o: found[o] for o in OUTCOMES}


def law_note_counts(runs: Iterable[CellRun]) -> dict[str, int]:
    """Runs whose law gave something up, per kind of note (its text before the colon:
    a relaxed or an infeasible QP), each run counted once a kind, sorted by kind."""
    noted: dict[str, int] = {}
    for run in runs:
        for kind in {note.split(":")[0] for note in run.law_notes or {}}:
            noted[kind] = noted.get(kind, 0) + 1
    return dict(sorted(noted.items()))


@dataclass(frozen=True)
class Chunk:
    """Cells of one scenario to run in one process, as plain data.

    Attributes:
        document: `Scenario.resolved()`.
        source: Where the scenario came from (relative paths resolve beside it).
        cells: The runs to make.
        t_final: End of every run [s].
        tolerance: Distance to the target that counts as reached [m].
    """

    document: JsonObject
    source: str
    cells: tuple[Cell, ...]
    t_final: float
    tolerance: float


def run_chunk(chunk: Chunk) -> list[CellRun]:
    """The runs of a chunk's cells, in order; a cell MuJoCo fails on is `failed`, with the
    error, and the others are kept."""
    scenario = parse_scenario(chunk.document, MODELS_DIR.parent / chunk.source)
    runs = []
    for cell in chunk.cells:
        try:
            start = starting_at(scenario, cell.q, cell.rates)
            runs.append(run_cell(start, chunk.t_final, chunk.tolerance, cell.stress))
        except (ModelError, QpError) as err:  # this cell failed; the others run on
            runs.append(CellRun("failed", None, error=str(err)))
    return runs


def run_cells(
    scenario: Scenario,
    cells: Sequence[Cell],
    t_final: float,
    tolerance: float,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int], object] | None = None,
    chunk: int = CHUNK,
) -> list[CellRun]:
    """Every cell's run, in chunks on local processes or a Dask cluster, in cell order.

    Args:
        scenario: What each cell runs (its start replaced by the cell's).
        cells: The runs.
        t_final: End of every run [s].
        tolerance: Distance to the target that counts as reached [m].
        workers: Local worker processes (default: the machine's cores; 1: this one).
        scheduler: Address of a Dask scheduler (tcp://HOST:PORT) to run the chunks on.
        progress: Called with the number of cells just finished.
        chunk: Cells a worker runs at a time (a few dozen runs want 1, to spread them).

    Raises:
        BackendError: A worker died or the scheduler cannot be reached.
    """
    document, source = scenario.resolved(), str(scenario.source)
    chunks = [
        Chunk(document, source, tuple(cells[i : i + chunk]), t_final, tolerance)
        for i in range(0, len(cells), chunk)
    ]
    tick = progress or (lambda _n: None)
    results = map_ordered(run_chunk, chunks, workers, scheduler, lambda c: tick(len(c.cells)))
    return [run for chunk in results for run in chunk]
