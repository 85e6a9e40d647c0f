"""The kinematic runs from a set of starts at rest, in chunks on this process, local
workers or a Dask cluster, gathered in start order; a chunk that raises leaves its starts
`failed` and the others kept."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.choices import Array
from sim.folders import MODELS_DIR
from sim.integrate.batch import integrate_or_error, states_at_rest
from sim.integrate.batch_result import BatchResult
from sim.json_document import JsonObject
from sim.scenario import Scenario, parse_scenario
from sim.studies.parallel import map_ordered
from sim.studies.sweep.options import Progress, SweepOptions


@dataclass(frozen=True)
class FailedChunk:
    """A chunk of a map's starts whose integration raised; its starts are `failed`.

    Attributes:
        starts: Indices of its first and last start in the map's runs.
        theta_deg: Joint angles of its first and last start [deg].
        error: The error, in one line.
    """

    starts: tuple[int, int]
    theta_deg: list[list[float]]
    error: str


# Starts a worker integrates at once when a map is distributed: each trajectory is
# integrated on its own, so the chunks give the whole batch's numbers bit for bit.
CHUNK = 4096


@dataclass(frozen=True)
class Chunk:
    """Starts at rest of one scenario, as plain data for a worker.

    Attributes:
        document: `Scenario.resolved()`.
        source: Where the scenario came from.
        q: Joint angles of the starts (m, n) [rad].
        options: The sweep's options.
    """

    document: JsonObject
    source: str
    q: Array
    options: SweepOptions


def integrate_chunk(chunk: Chunk, progress: Progress | None = None) -> BatchResult | str:
    """The batched runs of a chunk's starts, or the error they raised, in one line."""
    scenario = parse_scenario(chunk.document, MODELS_DIR.parent / chunk.source)
    x0 = states_at_rest(scenario.geometry, chunk.q)
    return integrate_or_error(
        scenario.control_law(), x0, chunk.options.batch_options(scenario), progress
    )


def integrate_starts(
    scenario: Scenario,
    q: Array,
    options: SweepOptions,
    progress: Progress | None = None,
    workers: int | None = 1,
    scheduler: str | None = None,
) -> tuple[BatchResult, tuple[FailedChunk, ...]]:
    """The kinematic runs from rest at configurations q (m, n) [rad], in their order.

    Args:
        scenario: The scenario.
        q: The starts' joint angles.
        options: End time, tolerances.
        progress: Called with the number of runs just finished.
        workers: Local worker processes, each integrating `CHUNK` starts at a time; 1
            (the default) runs here, the law using every core.
        scheduler: Address of a Dask scheduler (tcp://HOST:PORT) to run the chunks on.

    Returns:
        The runs, the same whoever ran them, and the chunks that raised (their starts
        `failed`, the others kept).
    """
    batch = options.batch_options(scenario)
    # One chunk of everything when run here: the law then spreads it over every core.
    size = max(len(q), 1) if workers == 1 and scheduler is None else CHUNK
    document, source = scenario.resolved(), str(scenario.source)
    chunks = [Chunk(document, source, q[i : i + size], options) for i in range(0, len(q), size)]
    if workers == 1 and scheduler is None:
        parts = [integrate_chunk(chunk, progress) for chunk in chunks]
    else:
        tick = progress or (lambda _n: None)
        parts = map_ordered(integrate_chunk, chunks, workers, scheduler, lambda c: tick(len(c.q)))
    names, results, errors = scenario.controller().names, [], []
    for chunk, part, first in zip(chunks, parts, range(0, len(q), size), strict=True):
        if isinstance(part, str):
            last = first + len(chunk.q) - 1
            theta = np.degrees(chunk.q[[0, -1]]).round(4).tolist()
            errors.append(FailedChunk((first, last), theta, part))
            part = BatchResult.failed(states_at_rest(scenario.geometry, chunk.q), names, batch)
        results.append(part)
    empty = BatchResult.failed(states_at_rest(scenario.geometry, q), names, batch)
    return (BatchResult.joined(results) if results else empty), tuple(errors)
