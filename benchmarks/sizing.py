"""The next scale on paper: what a 1000 x 1000 physics map and a 10^6-start sampled map
would take, from costs measured in the same run.

Measured here, on this machine's `workers` processes: a physics map of each law on a
small grid of the same scenario and run length (its mean physics steps per inside cell,
and its cost per step of one core: wall time x workers / steps, so that the pool's
start-up, chunking and scaling losses are inside it), the same map of the paper's law
on a Dask `LocalCluster` of as many workers (its wall time over the local pool's), the
cells inside D(V) of the large grid (counted, not estimated), and a batch of sampled
starts integrated kinematically by the batch integrator (its cost per start of one core).

Sized from them: steps = starts x mean steps per start; core-hours = steps x cost per
step (kinematic: starts x cost per start); and the Dask cluster that runs the map in an
hour, ceil(core-hours x Dask's overhead / 1 h) single-threaded workers, on the
assumption that the overhead measured on `workers` processes holds on many (the
scheduler's per-chunk cost grows with the chunks, which this run does not measure).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import distributed
import numba

from benchmarks.results import Machine
from sim.integrate.batch import integrate_batch, states_at_rest
from sim.scenario import Scenario
from sim.studies.parallel import FREE_PORTS
from sim.studies.sweep.domain import random_configurations
from sim.studies.sweep.options import SweepOptions
from sim.studies.sweep.physics import physics_map
from sim.studies.sweep.plan import map_plan

LAWS = ("lyapunov", "cbf")
HOUR = 3600.0  # [s]
# Cells per axis of the measured physics maps: about 70 runs of Scenario 2, tens of
# seconds a law on 2 cores, enough for the mean steps of a cell and a step's cost.
SIZING_SAMPLE_GRID = 20


@dataclass(frozen=True)
class MapSize:
    """What one map would take.

    Attributes:
        map: What is sized ("physics", "kinematic").
        law: Its law ("lyapunov", "cbf").
        layout: "grid" (every inside cell of `SizingBench.grid`) or "sampled".
        starts: Its runs.
        steps: Physics steps of all its runs (None for a kinematic map).
        core_hours: CPU time at the measured cost [core-hours].
        cores_for_one_hour: Single-threaded Dask workers that run it in an hour.
    """

    map: str
    law: str
    layout: str
    starts: int
    steps: float | None
    core_hours: float
    cores_for_one_hour: int


@dataclass(frozen=True)
class SizingBench:
    """The measured costs and the maps sized from them (`bench_sizing`).

    Attributes:
        scenario: Its name.
        avoidance: Its variant.
        t_final: End of each run [s].
        workers: Processes that measured the costs.
        sample_grid: Cells per axis of the measured physics maps.
        sample_cells: Their cells inside D(V).
        steps_per_cell: Their mean physics steps per inside cell, by law.
        core_us_per_step: Their cost per physics step of one core, by law [us].
        dask_over_local: The paper's law's map on a Dask LocalCluster over the local pool.
        kinematic_starts: Sampled starts integrated kinematically.
        kinematic_threads: The threads that integrated them.
        kinematic_core_ms_per_start: Their cost per start of one core [ms]: wall time x
            threads / starts.
        grid: Cells per axis of the sized grid map.
        grid_inside: Its cells inside D(V).
        sampled_starts: Starts of the sized sampled maps.
        sizes: The maps sized.
        machine: Where it ran.
    """

    scenario: str
    avoidance: str
    t_final: float
    workers: int
    sample_grid: int
    sample_cells: int
    steps_per_cell: dict[str, float]
    core_us_per_step: dict[str, float]
    dask_over_local: float
    kinematic_starts: int
    kinematic_threads: int
    kinematic_core_ms_per_start: float
    grid: int
    grid_inside: int
    sampled_starts: int
    sizes: list[MapSize]
    machine: Machine


def bench_sizing(
    scenario: Scenario,
    grid: int = 1000,
    sampled: int = 1_000_000,
    sample_grid: int = SIZING_SAMPLE_GRID,
    kinematic_starts: int = 10_000,
    t_final: float = 40.0,
    workers: int = 2,
) -> SizingBench:
    """Measure the costs (module docstring) and size the maps from them.

    Args:
        scenario: The scenario mapped (its variant decides the domain).
        grid: Cells per axis of the sized grid map.
        sampled: Starts of the sized sampled maps.
        sample_grid: Cells per axis of the measured physics maps.
        kinematic_starts: Sampled starts of the measured kinematic batch.
        t_final: End of every run [s], measured and sized.
        workers: Processes (and Dask workers) that measure.

    Returns:
        The measured costs and, for each map, its steps, core-hours and cluster.
    """
    sample = SweepOptions(grid=sample_grid, t_final=t_final)
    steps_per_cell, core_us, wall = {}, {}, {}
    for law in LAWS:
        start = time.perf_counter()
        mapped = physics_map(map_plan(scenario.with_law(law), sample), workers)
        wall[law] = time.perf_counter() - start
        steps = sum(r.steps for r in mapped.runs)
        steps_per_cell[law] = steps / len(mapped.runs)
        core_us[law] = 1e6 * wall[law] * workers / steps
    cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, **FREE_PORTS)
    paper = scenario.with_law("lyapunov")
    with cluster:  # started before the clock, as the local pool's start-up is inside its
        start = time.perf_counter()
        physics_map(map_plan(paper, sample), scheduler=cluster.scheduler_address)
        dask_over_local = (time.perf_counter() - start) / wall["lyapunov"]
    controller = paper.controller()
    q = random_configurations(scenario, controller, kinematic_starts, seed=0)
    x0 = states_at_rest(scenario.geometry, q)
    batch = SweepOptions(t_final=t_final).batch_options(scenario)
    threads: int = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]
    start = time.perf_counter()
    integrate_batch(controller, x0, batch)  # on `threads` threads (`sim.integrate.batch`)
    kinematic_ms = 1e3 * (time.perf_counter() - start) * threads / kinematic_starts
    inside = map_plan(scenario, SweepOptions(grid=grid)).runs

    def size(what: str, law: str, layout: str, starts: int) -> MapSize:
        if what == "kinematic":
            steps, seconds = None, starts * kinematic_ms * 1e-3
        else:
            steps = starts * steps_per_cell[law]
            seconds = steps * core_us[law] * 1e-6
        hours = seconds / HOUR
        cores = max(1, math.ceil(hours * dask_over_local))
        return MapSize(what, law, layout, starts, steps, hours, cores)

    sizes = [
        *(size("physics", law, "grid", inside) for law in LAWS),
        *(size("physics", law, "sampled", sampled) for law in LAWS),
        size("kinematic", "lyapunov", "sampled", sampled),
    ]
    return SizingBench(
        scenario=scenario.name,
        avoidance=scenario.variant,
        t_final=t_final,
        workers=workers,
        sample_grid=sample_grid,
        sample_cells=len(mapped.runs),
        steps_per_cell=steps_per_cell,
        core_us_per_step=core_us,
        dask_over_local=dask_over_local,
        kinematic_starts=kinematic_starts,
        kinematic_threads=threads,
        kinematic_core_ms_per_start=kinematic_ms,
        grid=grid,
        grid_inside=inside,
        sampled_starts=sampled,
        sizes=sizes,
        machine=Machine.now(),
    )
