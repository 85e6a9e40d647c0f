"""Independent dynamic runs in parallel: a local process pool, or a Dask cluster.

A task is plain data (a resolved scenario document and run settings), so it pickles to
any worker; a worker rebuilds the scenario and returns a small summary, never a
trajectory. With `scheduler` set, the same tasks go to `dask.distributed` instead.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.context
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, TypeVar

import numba

from sim.common import MODELS_DIR, REACH_TOLERANCE
from sim.errors import BackendError
from sim.physics.stress import Stress
from sim.runner import run
from sim.scenario import Scenario, parse_scenario


@dataclass(frozen=True)
class Task:
    """One dynamic run, as data.

    Attributes:
        document: `Scenario.resolved()`.
        source: Where the scenario came from (relative paths resolve beside it).
        t_final: End time [s].
        stress: `Stress.as_json()`.
        tolerance: Final distance to the target that counts as reached [m].
    """

    document: dict[str, Any]
    source: str
    t_final: float
    stress: dict[str, Any]
    tolerance: float = REACH_TOLERANCE

    @classmethod
    def of(
        cls, scenario: Scenario, t_final: float, stress: Stress, tolerance: float = REACH_TOLERANCE
    ) -> Task:
        return cls(scenario.resolved(), str(scenario.source), t_final, stress.as_json(), tolerance)


def run_task(task: Task) -> dict[str, Any]:
    """Run one task and summarise it: outcome, final distance, contacts, clearance."""
    scenario = parse_scenario(task.document, MODELS_DIR.parent / task.source)
    result = run(scenario, "dynamic", t_final=task.t_final, stress=Stress.from_dict(task.stress))
    summary, stop = result.report.summary, result.trajectory.stop
    assert summary.physics is not None  # a dynamic run
    distance = summary.final.distance
    if stop is not None:
        outcome = "left_domain" if stop.left_domain else "failed"
    else:
        outcome = "reached" if distance < task.tolerance else "not_reached"
    return {
        "stress": task.stress,
        "outcome": outcome,
        "stop": None if stop is None else str(stop),
        "final_distance": distance,
        "contact_count": summary.physics.contact_count,
        "min_clearance": min(summary.physics.min_clearance.values()),
        "saturated_steps": summary.physics.saturated_steps,
        "max_abs_torque": summary.physics.max_abs_torque,
        "time_to_reach": summary.time_to_reach,
    }


def run_tasks(
    tasks: Sequence[Task],
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int], None] | None = None,
) -> list[dict[str, Any]]:
    """Run dynamic-run tasks in parallel (`map_ordered` of `run_task`); results in order."""
    tick = progress or (lambda _n: None)
    return map_ordered(run_task, list(tasks), workers, scheduler, lambda _item: tick(1))


T = TypeVar("T")
R = TypeVar("R")


def map_ordered(
    function: Callable[[T], R],
    items: list[T],
    workers: int | None = None,
    scheduler: str | None = None,
    done: Callable[[T], object] | None = None,
) -> list[R]:
    """`function` of each item on local processes or a Dask cluster, results in item order.

    The results do not depend on who ran them: each item is computed on its own from
    plain data, and they are gathered in the order of `items`.

    Args:
        function: A module-level function (it travels to the workers by name).
        items: Its arguments, plain data.
        workers: Local worker processes (default: the machine's cores); 1 runs here.
        scheduler: Address of a Dask scheduler (tcp://HOST:PORT); the items go there.
        done: Called with each item once its result is in (a progress bar).

    Raises:
        BackendError: The scheduler cannot be reached.
    """
    tick = done or (lambda _item: None)
    if scheduler is not None:
        return _map_on_dask(function, items, scheduler, tick)
    workers = workers or os.cpu_count() or 1
    results: list[R] = []
    if workers == 1:
        for item in items:
            results.append(function(item))
            tick(item)
        return results
    try:
        with ProcessPoolExecutor(max_workers=workers, mp_context=_context()) as pool:
            for item, result in zip(items, pool.map(function, items), strict=True):
                results.append(result)
                tick(item)
    except BrokenProcessPool as err:  # a worker killed (MuJoCo's fatal error ends it)
        raise BackendError(
            f"a worker process died after {len(results)} of {len(items)} items: {err}"
        ) from None
    return results


def _context() -> multiprocessing.context.BaseContext:
    """fork, fast, unless numba's threads have started in this process: a process using
    GNU OpenMP cannot fork safely (a child evaluating a large batch aborts), so then
    forkserver, whose workers start clean but must import the project (about a second)."""
    try:
        numba.threading_layer()
    except ValueError:  # no parallel code has run here
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("forkserver")


def _map_on_dask(
    function: Callable[[T], R], items: list[T], scheduler: str, tick: Callable[[T], object]
) -> list[R]:
    from distributed import Client, as_completed

    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError) as err:
        raise BackendError(f"cannot reach the Dask scheduler at {scheduler}: {err}") from None
    with client:
        futures = client.map(function, items, pure=False)
        index = {future.key: i for i, future in enumerate(futures)}
        for future in as_completed(futures):
            tick(items[index[future.key]])
        return client.gather(futures)
