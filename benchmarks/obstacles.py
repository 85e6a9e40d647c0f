"""The benchmark of obstacle kinds: the paper's law in the pillar example's room with one
obstacle in five forms (`obstacle_scenes.toml`: a disc and a box at the same place, the
two drifting alike with the box turning too, and the box drifting without turning), each
kind's compiled rows through the kinds' door, each box timed against the disc of its
motion.

Timed side by side in one process, fastest of `repeats` rounds, each round every form
in turn: a whole closed-loop run on MuJoCo (per physics step) and the batched kinematic
integrator on the starts of a map inside every form's domain (per start, and per step
of the integrator: the shapes take the runs along different trajectories, of different
step counts, so the cost of a step is what compares the kinds' code). The maps run on
one thread: on two, the other core's load on a shared machine moved their times by a
third from run to run, where the closed loop's moved by a few per cent.
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numba
import numpy as np

from benchmarks.physics import fastest
from benchmarks.results import Machine
from benchmarks.targets import TARGETS
from sim.folders import MODELS_DIR
from sim.integrate.batch import integrate_batch, states_at_rest
from sim.integrate.batch_result import BatchResult
from sim.physics.loop import DynamicOptions, simulate_dynamic
from sim.scenario import Scenario, load_scenario, parse_scenario
from sim.studies.sweep.options import SweepOptions
from sim.studies.sweep.plan import map_plan

SCENES = Path(__file__).with_name("obstacle_scenes.toml")
BASE = MODELS_DIR / "examples" / "scenario2-pillar.toml"
# Each box's form and the disc's it is timed against.
AGAINST = {"fixed_box": "fixed_disc", "moving_box": "moving_disc", "drifting_box": "moving_disc"}


@dataclass(frozen=True)
class ObstaclesBench:
    """The closed loop and the batched integrator with each form of the obstacle.

    Attributes:
        scenario: The scenario the obstacle is put in.
        steps: Physics steps per closed-loop run.
        repeats: Rounds, of which each figure is the fastest.
        starts: Starts of the batched map (inside every form's domain).
        us_per_step: Each form's closed loop [us per physics step].
        ms_per_start: Each form's batched map [ms per start].
        map_steps: Each form's integrator steps in the map, accepted and rejected.
        us_per_map_step: Each form's batched map [us per integrator step].
        loop_over_disc: Each box's closed loop over its disc's (`AGAINST`).
        map_over_disc: Each box's batched map per integrator step over its disc's.
        machine: Where it ran.
    """

    scenario: str
    steps: int
    repeats: int
    starts: int
    us_per_step: dict[str, float]
    ms_per_start: dict[str, float]
    map_steps: dict[str, int]
    us_per_map_step: dict[str, float]
    loop_over_disc: dict[str, float]
    map_over_disc: dict[str, float]
    machine: Machine


def scenes() -> dict[str, Scenario]:
    """The pillar example with each obstacle of `SCENES` in place of its pillar."""
    base = load_scenario(str(BASE))
    with SCENES.open("rb") as handle:
        tables = tomllib.load(handle)
    return {
        form: parse_scenario({**base.resolved(), "obstacle": [table]}, base.source)
        for form, table in tables.items()
    }


def bench_obstacles(t_final: float = 10.0, grid: int = 50, repeats: int = 9) -> ObstaclesBench:
    """Time each form's closed loop (`t_final` [s] runs) and batched map (the cells of a
    `grid` x `grid` map inside every form's domain), side by side."""
    forms = scenes()
    options = DynamicOptions()
    x0 = _common_starts(forms, grid)
    runs: dict[str, Callable[[], object]] = {}
    for form, s in forms.items():
        runs[f"loop {form}"] = partial(simulate_dynamic, s, s.controller(), t_final, options)
        batch = map_plan(s, SweepOptions(grid=grid)).batch
        runs[f"map {form}"] = partial(integrate_batch, s.controller(), x0, batch)
    # Compiled on first use (or loaded from the cache), and the maps' step counts: untimed.
    done = {name: run() for name, run in runs.items()}
    map_steps = {}
    for form in forms:
        result = done[f"map {form}"]
        assert isinstance(result, BatchResult)
        map_steps[form] = int(result.steps.sum() + result.rejected.sum())
    with _one_thread():
        best = fastest(runs, repeats)
    reference = next(iter(forms.values()))
    steps = round(t_final / reference.dt)
    us = {form: 1e6 * best[f"loop {form}"] / steps for form in forms}
    ms = {form: 1e3 * best[f"map {form}"] / len(x0) for form in forms}
    per_step = {form: 1e6 * best[f"map {form}"] / map_steps[form] for form in forms}
    return ObstaclesBench(
        scenario=reference.name,
        steps=steps,
        repeats=repeats,
        starts=len(x0),
        us_per_step=us,
        ms_per_start=ms,
        map_steps=map_steps,
        us_per_map_step=per_step,
        loop_over_disc={box: us[box] / us[disc] for box, disc in AGAINST.items()},
        map_over_disc={box: per_step[box] / per_step[disc] for box, disc in AGAINST.items()},
        machine=Machine.now(),
    )


@contextmanager
def _one_thread() -> Iterator[None]:
    """The batched integrator on one thread (it reads numba's configured count)."""
    config: Any = numba.config
    threads = config.NUMBA_NUM_THREADS
    config.NUMBA_NUM_THREADS = 1
    try:
        yield
    finally:
        config.NUMBA_NUM_THREADS = threads


def _common_starts(forms: dict[str, Scenario], grid: int) -> np.ndarray:
    """States at rest at the map cells inside every form's domain (r, 2 + 2n)."""
    plans = [map_plan(s, SweepOptions(grid=grid)) for s in forms.values()]
    inside = np.logical_and.reduce([plan.inside for plan in plans])
    first, second = np.meshgrid(plans[0].first, plans[0].second, indexing="ij")
    q = np.stack((first[inside], second[inside]), axis=1)
    return states_at_rest(next(iter(forms.values())).geometry, q)


def print_obstacles(r: ObstaclesBench) -> None:
    """The figures and their targets, one line each."""
    print(
        f"{r.scenario}, the paper's law, one obstacle in each form (fastest of {r.repeats}; "
        f"{r.machine.cpus} CPUs, load {r.machine.load_1min}):"
    )
    for form in r.us_per_step:
        print(
            f"  {form:12} closed loop {r.us_per_step[form]:6.2f} us/step; batched map of "
            f"{r.starts} starts {r.ms_per_start[form]:.3f} ms/start, "
            f"{r.map_steps[form]} integrator steps, {r.us_per_map_step[form]:.2f} us each"
        )
    for box in AGAINST:
        print(TARGETS[f"loop_{box}"].verdict(r.loop_over_disc[box]))
        print(TARGETS[f"map_{box}"].verdict(r.map_over_disc[box]))
