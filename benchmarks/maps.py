"""The benchmarks of the maps: the batched integrator's map of many states at rest timed
against per-trajectory LSODA runs of a sample of them (outcome agreement, memory) and
against itself with a user's own avoidance functions, and the physics map timed against
its floor, its scaling, Dask and `mujoco.batch.Batch`."""

from __future__ import annotations

import math
import resource
import sys
import time
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from dataclasses import fields, replace

import numpy as np

from benchmarks.batch_way import batch_way
from benchmarks.results import (
    BatchedTolerances,
    BatchWay,
    Disagreement,
    Machine,
    MapBench,
    MapTiming,
    PhysicsMapBench,
    SampleTiming,
    UsersFunctionsTiming,
)
from controller import AvoidanceTerm, LyapunovController
from controller.avoidance import AffineAvoidance
from sim.choices import Array
from sim.integrate.batch import integrate_batch, states_at_rest
from sim.integrate.kinematic import ATOL, RTOL
from sim.integrate.options import BatchOptions
from sim.integrate.per_start import integrate_each
from sim.integrate.tableau import ARK324_NAME
from sim.outcome import OUTCOMES
from sim.outputs.report import SolverSettings
from sim.scenario import Scenario
from sim.studies.sweep.options import Progress, SweepOptions
from sim.studies.sweep.plan import map_plan

# Opens a progress callback for a phase of the benchmark: (runs in it, its label).
Bars = Callable[[int, str], AbstractContextManager[Progress | None]]


def _no_bars(total: int, label: str) -> AbstractContextManager[None]:
    """No progress shown."""
    return nullcontext()


def bench_sweep(
    scenario: Scenario,
    points: int = 10_000,
    sample: int = 200,
    seed: int = 0,
    options: SweepOptions | None = None,
    bars: Bars = _no_bars,
) -> MapBench:
    """Time a batched map of `points` states at rest against per-trajectory LSODA runs.

    The map's grid is the smallest n x n whose inside cells number at least `points`;
    `points` of them, evenly spread, are integrated by `integrate_batch` (wall clock,
    peak resident memory of the process after it). A seeded sample of `sample` of those
    is then run one by one by `integrate_each` twice: at the batch's own tolerances
    (the per-start `solve_ivp` loop a user would write: the speed-up is against this) and
    at the project's tight ones (rtol 1e-10, atol 1e-12: the outcomes the map must
    agree with), each with a terminal event at W_i = DOMAIN_EDGE; by the batch again on
    its own, to t_final without settling (like for like with LSODA); and by the batch
    with the scenario's avoidance functions as a user's own (`_users_own`), which the
    compiled integrator has NumPy evaluate, against the same sample compiled.

    Args:
        scenario: The scenario.
        points: States in the map.
        sample: States of the map run one by one.
        seed: Seed of that sample.
        options: Tolerances and end time; defaults when None.
        bars: Progress of the map and of the reference runs; none by default.

    Returns:
        Timings [s], per-trajectory costs [ms], speed-ups, outcome agreement and memory.
    """
    opts = options or SweepOptions()
    batch = opts.batch_options(scenario)
    controller = scenario.controller()
    q = _bench_configurations(scenario, points)
    x0 = states_at_rest(scenario.geometry, q)
    with bars(len(x0), "batched map") as bar:
        start = time.perf_counter()
        mapped = integrate_batch(controller, x0, batch, bar)
        map_wall = time.perf_counter() - start
    peak_rss = _peak_rss_bytes()
    pick = np.sort(
        np.random.default_rng(seed).choice(len(x0), size=min(sample, len(x0)), replace=False)
    )
    matched_tolerances = (batch.rtol, batch.atol)
    with bars(len(pick), "per-trajectory LSODA, same tolerance") as bar:
        start = time.perf_counter()
        matched = integrate_each(controller, x0[pick], batch, bar, matched_tolerances)
        matched_wall = time.perf_counter() - start
    with bars(len(pick), "per-trajectory LSODA, tight") as bar:
        start = time.perf_counter()
        reference = integrate_each(controller, x0[pick], batch, bar, (RTOL, ATOL))
        ref_wall = time.perf_counter() - start
    start = time.perf_counter()
    again = integrate_batch(controller, x0[pick], replace(batch, settle=False))
    sample_wall = time.perf_counter() - start
    users = _users_functions_timing(controller, x0[pick], batch)
    agree = mapped.outcome[pick] == reference.outcome
    both = np.isfinite(mapped.time_to_reach[pick]) & np.isfinite(reference.time_to_reach)
    ttr_diff = np.abs(mapped.time_to_reach[pick] - reference.time_to_reach)[both]
    final_diff = np.abs(again.final - reference.final).max(axis=1)
    per_map = map_wall / len(x0)
    per_ref = ref_wall / len(pick)
    per_matched = matched_wall / len(pick)
    disagreements = [
        Disagreement(
            np.degrees(q[pick[i]]).round(4).tolist(),
            OUTCOMES[mapped.outcome[pick[i]]],
            OUTCOMES[reference.outcome[i]],
        )
        for i in np.flatnonzero(~agree)
    ]
    return MapBench(
        scenario=scenario.name,
        avoidance=scenario.variant,
        t_final=batch.t_final,
        batched=BatchedTolerances(ARK324_NAME, batch.rtol, batch.atol, batch.settle),
        reference=SolverSettings("LSODA", RTOL, ATOL),
        matched_reference=SolverSettings("LSODA", batch.rtol, batch.atol),
        map=MapTiming(
            points=len(x0),
            wall_s=round(map_wall, 3),
            per_trajectory_ms=round(1e3 * per_map, 4),
            counts=mapped.counts(),
            steps_mean=round(float(mapped.steps.mean()), 1),
            peak_rss_MiB=round(peak_rss / 2**20, 1),
        ),
        sample=SampleTiming(
            points=len(pick),
            seed=seed,
            reference_wall_s=round(ref_wall, 3),
            reference_per_trajectory_ms=round(1e3 * per_ref, 3),
            matched_reference_wall_s=round(matched_wall, 3),
            matched_reference_per_trajectory_ms=round(1e3 * per_matched, 3),
            matched_reference_outcome_agreement=round(
                float((matched.outcome == reference.outcome).mean()), 4
            ),
            batched_alone_wall_s=round(sample_wall, 3),
            reference_counts=reference.counts(),
            outcome_agreement=round(float(agree.mean()), 4),
            disagreements=disagreements,
            time_to_reach_max_diff_s=round(float(ttr_diff.max()), 4) if ttr_diff.size else None,
            final_state_max_diff=float(final_diff.max()),
            final_state_median_diff=float(np.median(final_diff)),
        ),
        speedup_per_trajectory=round(per_matched / per_map, 1),
        speedup_sample_alone=round(matched_wall / sample_wall, 1),
        speedup_per_trajectory_against_tight=round(per_ref / per_map, 1),
        users_functions=users,
        machine=Machine.now(),
    )


class UsersAffine(AffineAvoidance):
    """An affine avoidance function as a user's own subclass: the same W, which the law
    cannot compile (`LyapunovController.compiled_table` takes its classes only)."""


def _users_own(controller: LyapunovController) -> LyapunovController:
    """The controller with its affine avoidance functions as `UsersAffine`."""
    terms = []
    for term in controller.terms:
        f = term.function
        if type(f) is AffineAvoidance:
            f = UsersAffine(**{field.name: getattr(f, field.name) for field in fields(f)})
        terms.append(AvoidanceTerm(f, term.beta))
    return replace(controller, terms=tuple(terms))


def _users_functions_timing(
    controller: LyapunovController, x0: Array, batch: BatchOptions
) -> UsersFunctionsTiming:
    """The starts x0 integrated with the controller's functions compiled and as a user's
    own (their NumPy code asked for values by the compiled integrator), each timed."""
    users = _users_own(controller)
    wall = {}
    result = {}
    for name, law in (("compiled", controller), ("users", users)):
        start = time.perf_counter()
        result[name] = integrate_batch(law, x0, batch)
        wall[name] = time.perf_counter() - start
    compiled, own = result["compiled"], result["users"]
    return UsersFunctionsTiming(
        points=len(x0),
        compiled_wall_s=round(wall["compiled"], 3),
        users_wall_s=round(wall["users"], 3),
        users_over_compiled=round(wall["users"] / wall["compiled"], 1),
        outcomes_equal=bool(np.array_equal(own.outcome, compiled.outcome)),
        final_state_max_diff=float(np.abs(own.final - compiled.final).max(initial=0.0)),
    )


def _bench_configurations(scenario: Scenario, points: int) -> Array:
    """`points` inside cells, evenly spread, of the smallest square grid with enough."""
    n = max(2, math.ceil(math.sqrt(points)))
    while True:
        q = map_plan(scenario, SweepOptions(grid=n)).starts
        if len(q) >= points:
            keep = np.unique(np.round(np.linspace(0, len(q) - 1, points)).astype(int))
            return q[keep]
        n = max(n + 1, math.ceil(n * math.sqrt(points / max(len(q), 1))))


def _peak_rss_bytes() -> int:
    """Peak resident set size of this process so far (Linux reports KiB)."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return int(peak) * (1 if sys.platform == "darwin" else 1024)


def bench_physics(
    scenario: Scenario, grid: int = 50, t_final: float = 10.0, workers: int = 2
) -> PhysicsMapBench:
    """A physics map timed against its floor, on 1 and `workers` processes and on Dask.

    The floor is the map's physics steps (each run's own, early stops included) times a
    bare `mj_step` (a Python loop replaying the scenario's own torques, `bench_dynamic`),
    divided by the workers: what the map would cost if the control law, inverse dynamics
    and everything else were free.

    Returns:
        Cells, steps, the bare step [us], the floor and the wall times [s], the ratio of
        the map on `workers` processes to the floor, the scaling efficiency from 1 to
        `workers` processes, the Dask LocalCluster's wall time over the local pool's, and
        the other way (`batch_way`: one `mujoco.batch.Batch` on `workers` threads) with
        its steps and its time over the local pool's.
    """
    import distributed

    from benchmarks.physics import bench_dynamic
    from sim.studies.parallel import FREE_PORTS
    from sim.studies.sweep.physics import physics_map

    plan = map_plan(scenario, SweepOptions(grid=grid, t_final=t_final))
    bare_us = bench_dynamic(scenario, t_final=2.0, repeats=3).us_per_step["bare_mj_step"]
    wall: dict[str, float] = {}
    for n in (1, workers):
        start = time.perf_counter()
        mapped = physics_map(plan, workers=n)
        wall[str(n)] = time.perf_counter() - start
    cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, **FREE_PORTS)
    with cluster:  # started before the clock; a local pool's start-up is inside its time
        start = time.perf_counter()
        physics_map(plan, scheduler=cluster.scheduler_address)
        wall["dask"] = time.perf_counter() - start
    steps = sum(r.steps for r in mapped.runs)  # a failed cell took none
    floor = steps * bare_us * 1e-6 / workers
    other = batch_way(scenario, plan.starts, t_final, workers)
    local = wall[str(workers)]
    return PhysicsMapBench(
        scenario=scenario.name,
        avoidance=scenario.variant,
        grid=grid,
        cells=len(mapped.runs),
        t_final=t_final,
        workers=workers,
        steps=steps,
        bare_mj_step_us=round(bare_us, 3),
        floor_s=round(floor, 3),
        wall_s={k: round(v, 3) for k, v in wall.items()},
        over_floor=round(local / floor, 3),
        scaling_efficiency=round(wall["1"] / (workers * local), 3),
        dask_over_local=round(wall["dask"] / local, 3),
        mujoco_batch=BatchWay(
            threads=workers,
            steps=other.steps,
            wall_s=round(other.wall_s, 3),
            law_s=round(other.law_s, 3),
            over_local=round(other.wall_s / local, 3),
        ),
        counts=mapped.counts(),
        machine=Machine.now(),
    )
