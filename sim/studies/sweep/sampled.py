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
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from sim.errors import ScenarioError
from sim.integrate.batch_result import BatchResult
from sim.outcome import KINEMATIC_OUTCOMES, OUTCOMES
from sim.scenario import Scenario
from sim.studies.judged_runs import JUDGED, Cell, CellRun, run_cells, transitions
from sim.studies.sweep.domain import Draw, draw_starts, joint_box
from sim.studies.sweep.header import summary_header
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


def not_reached(
    starts: np.ndarray, found: list[str], stop: Callable[[int], dict[str, Any]]
) -> dict[str, Any]:
    """The first `LISTED` runs whose outcome in `found` is not `reached`, each its index,
    start q0 [rad] and `stop(index)`, and how many more there are: a share names no
    start, and these are the ones to run again."""
    missed = [i for i, o in enumerate(found) if o != "reached"]
    runs = [{"start": i, "q0": starts[i].tolist(), **stop(i)} for i in missed[:LISTED]]
    return {"runs": runs, "more": len(missed) - len(runs)}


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

    def to_json(self) -> dict[str, Any]:
        """The sample's JSON summary: how it was drawn, each outcome's share and interval,
        and on MuJoCo each kinematic verdict's physics outcome."""
        batch = self.options.batch_options(self.scenario)
        kind = "sample" if self.physics is None else "physics-sample"
        summary = summary_header(self.scenario, kind, batch)
        d = self.draw
        summary["sample"] = {
            "requested": d.requested,
            "drawn": d.drawn,
            "accepted": len(d.q),
            "acceptance_rate": round(d.acceptance, 6),
            "seed": d.seed,
            "box_deg": np.degrees(joint_box(self.scenario)).round(6).tolist(),
            "points": "uniform over the joint box, at rest, kept inside D(V): x = (FK(q), q, 0)",
        }
        summary["kinematic"] = {o: asdict(s) for o, s in self.kinematic_shares().items()}
        k, names, joints = self.kinematic, self.kinematic.outcome_names(), len(d.q[0])
        summary["kinematic_not_reached"] = not_reached(
            d.q,
            names,
            lambda i: {
                "outcome": names[i],
                "t_end": float(k.t_end[i]),
                "q_end": k.final[i, 2 : 2 + joints].tolist(),
                "distance": float(k.distance[i]),
            },
        )
        if self.physics is not None:
            found = self.physics_shares() or {}
            summary["physics"] = {o: asdict(s) for o, s in found.items()}
            summary["physics_judged"] = JUDGED
            kinematic = self.kinematic.outcome_names()
            summary["kinematic_to_physics"] = transitions(kinematic, self.physics)
            runs = self.physics
            summary["physics_not_reached"] = not_reached(
                d.q, [r.outcome for r in runs], lambda i: runs[i].to_json()
            )
            summary["physics_errors"] = [
                {"start": i, "error": r.error} for i, r in enumerate(self.physics) if r.error
            ]
        if self.errors:
            summary["failed_chunks"] = [chunk.to_json() for chunk in self.errors]
        return summary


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
