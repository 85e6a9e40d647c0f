"""Independent dynamic runs in parallel: a local process pool, or a Dask cluster.

A task is plain data (a resolved scenario document and run settings), so it pickles to
any worker; a worker rebuilds the scenario and returns a small summary, never a
trajectory. With `scheduler` set, the same tasks go to `dask.distributed` instead.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

from sim.common import MODELS_DIR, REACH_TOLERANCE
from sim.errors import SimError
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
    """Run tasks in parallel; results in task order.

    Args:
        tasks: The runs.
        workers: Local worker processes (default: the machine's cores); 1 runs in
            this process.
        scheduler: Address of a Dask scheduler (tcp://HOST:PORT); the tasks go there.
        progress: Called with 1 as each task finishes.

    Raises:
        SimError: The scheduler cannot be reached.
    """
    tick = progress or (lambda _n: None)
    if scheduler is not None:
        return _run_on_dask(tasks, scheduler, tick)
    workers = workers or os.cpu_count() or 1
    if workers == 1:
        results = []
        for task in tasks:
            results.append(run_task(task))
            tick(1)
        return results
    with ProcessPoolExecutor(max_workers=workers) as pool:
        results = []
        for result in pool.map(run_task, tasks):
            results.append(result)
            tick(1)
        return results


def _run_on_dask(
    tasks: Sequence[Task], scheduler: str, tick: Callable[[int], None]
) -> list[dict[str, Any]]:
    from distributed import Client, as_completed

    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError) as err:
        raise SimError(f"cannot reach the Dask scheduler at {scheduler}: {err}") from None
    with client:
        futures = client.map(run_task, list(tasks), pure=False)
        for _ in as_completed(futures):
            tick(1)
        return client.gather(futures)
