"""The other way to run a physics map, timed so the choice is a measurement: every cell
stepped at once by MuJoCo 4's `mujoco.batch.Batch` on a thread pool, the law evaluated
on all of them in one call.

`Batch` has no `mj_inverse`, so the torques are the rigid-body equation of the
contact-free model, tau = M(q) u + b(q, w), from the bound `M` (MuJoCo's lower triangle
in compressed rows: `M_rowadr`, `M_colind`; every pair of joints for a chain of n links)
and `qfrc_bias`, current after each `step(stage=mjSTAGE_VEL)` of a persistent batch. A
run leaves the batch where the compiled loop stops it (some W_i <= 0, or a non-finite
law), so where no start is in contact at t = 0 (the compiled runner does not step those)
and MuJoCo does not warn, both ways take the same physics steps (checked on the
benchmarked map). What this way leaves out, and the compiled loop does not: reading
contacts, sampling the trajectory and the MuJoCo warning checks. Its time is therefore a
lower bound of what a full implementation on `Batch` would cost.
"""

from __future__ import annotations

import time

import mujoco
import mujoco.batch
import numpy as np

from benchmarks.results import BatchTiming
from controller import forward_kinematics
from sim.choices import Array
from sim.physics.loop import DynamicOptions, prepare
from sim.scenario import Scenario


def batch_way(scenario: Scenario, q0: Array, t_final: float, threads: int) -> BatchTiming:
    """Step every start (at rest at q0 (starts, n) [rad]) to t_final on one `Batch`.

    Returns:
        The loop's wall time, the steps taken and the part spent in the law.
    """
    model, _ = prepare(scenario, DynamicOptions(dt=scenario.dt))
    controller = scenario.controller()
    batch = mujoco.batch.Batch(model, len(q0), nthread=threads, persistent=True)
    velocity = mujoco.mjtStage.mjSTAGE_VEL.value
    batch.reset(stage=mujoco.mjtStage.mjSTAGE_NONE.value)
    qpos, qvel, ctrl = batch.bind("qpos"), batch.bind("qvel"), batch.bind("ctrl")
    qpos[:], qvel[:] = q0, 0.0
    batch.forward(stage=velocity)
    M, bias = batch.bind("M"), batch.bind("qfrc_bias")
    gear = model.actuator_gear[:, 0]
    # Entry k of a compressed row is M[row, col] and, M being symmetric, M[col, row].
    rows = np.repeat(np.arange(model.nv), model.M_rownnz)
    cols = np.asarray(model.M_colind)
    active = np.arange(len(q0))
    steps, law = 0, 0.0
    start = time.perf_counter()
    for _ in range(round(t_final / scenario.dt)):
        q, w = qpos[active], qvel[active]
        tick = time.perf_counter()
        evaluated = controller.evaluate(forward_kinematics(scenario.geometry, q), q, w)
        law += time.perf_counter() - tick
        u = evaluated.u
        going = np.all(evaluated.W > 0, axis=1) & np.all(np.isfinite(u), axis=1)
        active, u = active[going], u[going]
        if len(active) == 0:
            break
        inertia = np.zeros((len(active), model.nv, model.nv))
        inertia[:, rows, cols] = inertia[:, cols, rows] = M[active]
        tau = np.einsum("sij,sj->si", inertia, u) + bias[active]
        ctrl[active] = tau / gear
        batch.step(ids=active, stage=velocity)
        steps += len(active)
    return BatchTiming(time.perf_counter() - start, steps, law)
