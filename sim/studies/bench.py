"""Benchmarks: cost per physics step of the closed loop against a bare mj_step loop.

Figures are ratios measured side by side in one process (the machines are shared and
noisy): each variant runs `repeats` times, interleaved, and the fastest run counts.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

from controller import forward_kinematics
from sim.physics.inverse import InverseDynamics
from sim.physics.loop import DynamicOptions, prepare, simulate_dynamic
from sim.physics.scene import KEYFRAME
from sim.scenario import Scenario


def _fastest(runs: dict[str, Callable[[], None]], repeats: int) -> dict[str, float]:
    best = dict.fromkeys(runs, float("inf"))
    for _ in range(repeats):
        for name, fn in runs.items():
            start = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - start)
    return best


def bench_dynamic(scenario: Scenario, t_final: float = 2.0, repeats: int = 3) -> dict[str, Any]:
    """Per-step cost of the closed loop and of its parts, against bare mj_step.

    The bare loop replays the closed loop's own torques open-loop, so that it steps
    through the same states and contacts.

    Args:
        scenario: Scene and controller.
        t_final: Simulated time per measured run [s].
        repeats: Interleaved repetitions; the fastest counts.

    Returns:
        Microseconds per step of each variant and the ratios to the bare step.
    """
    options = DynamicOptions(dt=scenario.dt)
    controller = scenario.controller()
    n = round(t_final / options.dt)
    reference = simulate_dynamic(
        scenario, controller, t_final, DynamicOptions(dt=options.dt, output_step=options.dt)
    )
    assert reference.tau is not None
    torques = reference.tau[:n]
    states = np.concatenate((reference.q[:n], reference.w[:n]), axis=1)
    model, data = prepare(scenario, options)
    inverse = InverseDynamics(model)
    geometry = controller.geometry

    start = model.key(KEYFRAME).id

    def bare() -> None:
        mujoco.mj_resetDataKeyframe(model, data, start)
        for k in range(n):
            data.ctrl[:] = torques[k]
            mujoco.mj_step(model, data)

    def closed_loop() -> None:
        simulate_dynamic(scenario, controller, t_final, options)

    def control_law() -> None:
        for x in states:
            controller.evaluate(forward_kinematics(geometry, x[:2]), x[:2], x[2:])

    def inverse_dynamics() -> None:
        for x, tau in zip(states, torques, strict=True):
            inverse.torques(x[:2], x[2:], tau)

    batch = np.repeat(states, max(1, 100_000 // n), axis=0)[:100_000]

    def control_law_batch() -> None:
        controller.evaluate(forward_kinematics(geometry, batch[:, :2]), batch[:, :2], batch[:, 2:])

    bare()
    replayed = np.concatenate((data.qpos, data.qvel))
    final = np.concatenate((reference.q[n], reference.w[n]))
    if not np.allclose(replayed, final, atol=1e-6):
        raise RuntimeError("the bare replay did not retrace the closed loop's states")
    best = _fastest(
        {
            "bare_mj_step": bare,
            "closed_loop": closed_loop,
            "control_law": control_law,
            "mj_inverse": inverse_dynamics,
            "control_law_batch": control_law_batch,
        },
        repeats,
    )
    us = {name: 1e6 * seconds / n for name, seconds in best.items()}
    us["control_law_batch"] = 1e6 * best["control_law_batch"] / len(batch)
    return {
        "scenario": scenario.name,
        "steps": n,
        "us_per_step": us,
        "closed_loop_over_bare": us["closed_loop"] / us["bare_mj_step"],
        "control_law_over_bare": us["control_law"] / us["bare_mj_step"],
        "batched_control_law_over_bare": us["control_law_batch"] / us["bare_mj_step"],
        "batch_size": len(batch),
    }


def bench_parallel(scenario: Scenario, tasks: int = 8, t_final: float = 2.0) -> dict[str, Any]:
    """Throughput of independent dynamic runs on 1 and 2 local worker processes.

    Args:
        scenario: What each run simulates (mass factors 0.9..1.1 make the runs differ).
        tasks: Runs per measurement.
        t_final: Simulated time per run [s].

    Returns:
        Runs per second per worker count and the scaling efficiency rate_2 / (2 rate_1).
    """
    from sim.physics.stress import Stress
    from sim.studies.parallel import Task, run_tasks

    batch = [
        Task.of(scenario, t_final, Stress(mass_scale=float(m)))
        for m in np.linspace(0.9, 1.1, tasks)
    ]
    rate = {}
    for workers in (1, 2):
        start = time.perf_counter()
        run_tasks(batch, workers=workers)
        rate[workers] = tasks / (time.perf_counter() - start)
    return {
        "tasks": tasks,
        "t_final": t_final,
        "runs_per_second": {str(k): v for k, v in rate.items()},
        "scaling_efficiency": rate[2] / (2 * rate[1]),
    }
