"""The sampled map: starts at rest drawn uniformly over the joint box, those inside D(V)
kept, run kinematically (and on MuJoCo), each outcome's share with its 95 % Wilson
interval.

A grid map shows where each outcome lies in a plane through the start space; a sample
covers the whole joint box, however many joints the arm has, at the price of saying only
how often each outcome happens. With k of n runs ending in an outcome, the Wilson score
interval of its share p = k / n at z = 1.96 is

    (p + z^2 / 2n -+ z sqrt(p (1 - p) / n + z^2 / 4n^2)) / (1 + z^2 / n),

which, unlike p -+ z sqrt(p (1 - p) / n), stays inside [0, 1] and is not empty when an
outcome never or always happens.

The sample's JSON summary is a `SampledSummary` (`sampled_summary`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Generic, TypeVar

import numpy as np

from sim.errors import ScenarioError
from sim.integrate.batch_result import BatchResult
from sim.json_document import INLINE, OMIT_EMPTY
from sim.outcome import KINEMATIC_OUTCOMES, OUTCOMES
from sim.scenario import Scenario
from sim.studies.judged_runs import JUDGED, Cell, CellRun, run_cells, transitions
from sim.studies.sweep.domain import Draw, draw_starts, joint_box
from sim.studies.sweep.header import SummaryHeader, summary_header
from sim.studies.sweep.options import Progress, SweepOptions
from sim.studies.sweep.starts import FailedChunk, integrate_starts

Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile
LISTED = 1000  # runs that did not reach listed with their starts; those beyond, counted


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of the share k / n (module docstring); (0, 1) for n = 0."""
    if n == 0:
        return 0.0, 1.0
    p, z2 = k / n, z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    # At k = 0 and k = n a bound is 0 or 1 exactly, which the subtraction misses by 1e-17.
    low = 0.0 if k == 0 else max(0.0, centre - half)
    return low, 1.0 if k == n else min(1.0, centre + half)


@dataclass(frozen=True)
class Share:
    """How often one outcome happened among a sample's runs.

    Attributes:
        count: Runs with the outcome.
        share: count / runs.
        wilson95: Its 95 % Wilson score interval (low, high).
    """

    count: int
    share: float
    wilson95: tuple[float, float]

    @classmethod
    def of(cls, count: int, runs: int) -> Share:
        """The share of `count` in `runs`, unrounded: a bound of 1.7e-7 (1 in 10^6) kept
        off 0."""
        return cls(count, count / runs if runs else 0.0, wilson(count, runs))


def shares(found: list[str], outcomes: tuple[str, ...]) -> dict[str, Share]:
    """Each of `outcomes`' share of the runs whose outcomes are `found`."""
    return {o: Share.of(found.count(o), len(found)) for o in outcomes}


Run = TypeVar("Run")


@dataclass(frozen=True)
class Missed(Generic[Run]):
    """A run that did not reach, and where it started.

    Attributes:
        start: Its index among the sample's starts.
        q0: Its start [rad].
        run: How it ended (its fields written beside `start` and `q0`).
    """

    start: int
    q0: list[float]
    run: Run = field(metadata=INLINE)


@dataclass(frozen=True)
class NotReached(Generic[Run]):
    """The runs of a sample that did not reach: the first `LISTED`, and a count of the
    rest. A share names no start, and these are the ones to run again.

    Attributes:
        runs: The first `LISTED` of them, in start order.
        more: How many more there are.
    """

    runs: list[Missed[Run]]
    more: int


def not_reached(
    starts: np.ndarray, found: list[str], run: Callable[[int], Run]
) -> NotReached[Run]:
    """The runs whose outcome in `found` is not `reached`, each its index, start q0 [rad]
    and `run(index)`."""
    missed = [i for i, o in enumerate(found) if o != "reached"]
    runs = [Missed(i, starts[i].tolist(), run(i)) for i in missed[:LISTED]]
    return NotReached(runs, len(missed) - len(runs))


@dataclass(frozen=True)
class KinematicEnd:
    """How a kinematic run of a sample ended.

    Attributes:
        outcome: Its outcome.
        t_end: When it ended [s].
        q_end: Its joint angles at the end [rad].
        distance: Its end-effector's distance to the target at the end [m].
    """

    outcome: str
    t_end: float
    q_end: list[float]
    distance: float


@dataclass(frozen=True)
class SampledMap:
    """A sample of starts at rest and their runs.

    Attributes:
        scenario: What was run.
        draw: The starts and how they were drawn.
        options: End time and tolerances of the runs.
        kinematic: The kinematic runs, in the order of `draw.q`.
        errors: Chunks of kinematic runs that raised (their starts `failed`).
        physics: The MuJoCo runs of the same starts, or None for a kinematic sample.
    """

    scenario: Scenario
    draw: Draw
    options: SweepOptions
    kinematic: BatchResult
    errors: tuple[FailedChunk, ...]
    physics: list[CellRun] | None = None

    def kinematic_shares(self) -> dict[str, Share]:
        """Each kinematic outcome's share."""
        return shares(self.kinematic.outcome_names(), KINEMATIC_OUTCOMES)

    def physics_shares(self) -> dict[str, Share] | None:
        """Each outcome's share on MuJoCo; None for a kinematic sample."""
        if self.physics is None:
            return None
        return shares([r.outcome for r in self.physics], OUTCOMES)


@dataclass(frozen=True)
class SampleDraw:
    """How a sample's starts were drawn.

    Attributes:
        requested: Starts asked for.
        drawn: Candidates drawn to find them.
        accepted: Starts kept, inside D(V).
        acceptance_rate: accepted / drawn (`Draw.acceptance`).
        seed: The generator's seed.
        box_deg: The joint box they were drawn over, a (low, high) pair per joint [deg].
        points: What a start is, in words.
    """

    requested: int
    drawn: int
    accepted: int
    acceptance_rate: float
    seed: int
    box_deg: list[list[float]]
    points: str


@dataclass(frozen=True)
class StartError:
    """A start whose run MuJoCo or the law refused (then `failed`).

    Attributes:
        start: Its index among the sample's starts.
        error: Why, in one line.
    """

    start: int
    error: str


@dataclass(frozen=True)
class PhysicsSample:
    """The MuJoCo runs of a sample's starts, as its summary writes them.

    Attributes:
        physics: Each outcome's share on MuJoCo.
        physics_judged: How a MuJoCo run is judged (`sim.studies.judged_runs.JUDGED`).
        kinematic_to_physics: "KINEMATIC -> PHYSICS" outcome pairs of the same starts,
            counted.
        physics_not_reached: The MuJoCo runs that did not reach.
        physics_errors: The starts MuJoCo or the law refused.
    """

    physics: dict[str, Share]
    physics_judged: str
    kinematic_to_physics: dict[str, int]
    physics_not_reached: NotReached[CellRun]
    physics_errors: list[StartError]


@dataclass(frozen=True)
class SampledSummary:
    """The JSON summary of a sampled map (`sampled_summary`).

    Attributes:
        header: What ran and how (written in place); kind "sample", or "physics-sample"
            with MuJoCo runs.
        sample: How the starts were drawn.
        kinematic: Each kinematic outcome's share.
        kinematic_not_reached: The kinematic runs that did not reach.
        physics: The MuJoCo runs (written in place); left out for a kinematic sample.
        failed_chunks: The chunks of kinematic runs that raised; left out when none did.
    """

    header: SummaryHeader = field(metadata=INLINE)
    sample: SampleDraw
    kinematic: dict[str, Share]
    kinematic_not_reached: NotReached[KinematicEnd]
    physics: PhysicsSample | None = field(default=None, metadata=INLINE)
    failed_chunks: tuple[FailedChunk, ...] = field(default=(), metadata=OMIT_EMPTY)


def sampled_summary(m: SampledMap) -> SampledSummary:
    """The sample's JSON summary: how it was drawn, each outcome's share and interval,
    and on MuJoCo each kinematic verdict's physics outcome."""
    d, k = m.draw, m.kinematic
    names, joints = k.outcome_names(), len(d.q[0])
    physics = None
    found = m.physics_shares()
    if m.physics is not None and found is not None:
        runs = m.physics
        physics = PhysicsSample(
            physics=found,
            physics_judged=JUDGED,
            kinematic_to_physics=transitions(names, runs),
            physics_not_reached=not_reached(d.q, [r.outcome for r in runs], lambda i: runs[i]),
            physics_errors=[StartError(i, r.error) for i, r in enumerate(runs) if r.error],
        )
    return SampledSummary(
        header=summary_header(
            m.scenario,
            "sample" if m.physics is None else "physics-sample",
            m.options.batch_options(m.scenario),
        ),
        sample=SampleDraw(
            requested=d.requested,
            drawn=d.drawn,
            accepted=len(d.q),
            acceptance_rate=round(d.acceptance, 6),
            seed=d.seed,
            box_deg=np.degrees(joint_box(m.scenario)).round(6).tolist(),
            points="uniform over the joint box, at rest, kept inside D(V): x = (FK(q), q, 0)",
        ),
        kinematic=m.kinematic_shares(),
        kinematic_not_reached=not_reached(
            d.q,
            names,
            lambda i: KinematicEnd(
                outcome=names[i],
                t_end=float(k.t_end[i]),
                q_end=k.final[i, 2 : 2 + joints].tolist(),
                distance=float(k.distance[i]),
            ),
        ),
        physics=physics,
        failed_chunks=m.errors,
    )


def sampled_map(
    scenario: Scenario,
    count: int,
    options: SweepOptions,
    physics: bool = False,
    workers: int | None = 1,
    scheduler: str | None = None,
    progress: Progress | None = None,
) -> SampledMap:
    """Draw `count` starts (seeded by `options.seed`) and run them.

    Args:
        scenario: The scenario (its variant decides the domain).
        count: Starts asked for; at most `MAX_DRAWS_PER_START` x count are drawn.
        options: End time, tolerances, seed.
        physics: Also run every start on MuJoCo.
        workers: Local worker processes (1: this one; None: the cores); with `physics`,
            those of the MuJoCo runs, the kinematic ones running here.
        scheduler: Address of a Dask scheduler (tcp://HOST:PORT) to run on.
        progress: Called with the number of runs just finished.

    Raises:
        ScenarioError: No start drawn is inside the domain.
    """
    draw = draw_starts(scenario, scenario.controller(), count, options.seed)
    if len(draw.q) == 0:
        raise ScenarioError(
            f"{scenario.name}: none of {draw.drawn} starts drawn over the joint box is "
            "inside D(V); allowed: a scenario whose domain holds starts at rest"
        )
    # Beside MuJoCo runs the kinematic ones are cheap: here (the law on every core).
    here = 1 if physics else workers
    kinematic, errors = integrate_starts(scenario, draw.q, options, progress, here, scheduler)
    runs = None
    if physics:
        batch = options.batch_options(scenario)
        cells = [Cell(tuple(map(float, q))) for q in draw.q]
        runs = run_cells(
            scenario, cells, batch.t_final, options.tolerance, workers, scheduler, progress
        )
    return SampledMap(scenario, draw, options, kinematic, errors, runs)
