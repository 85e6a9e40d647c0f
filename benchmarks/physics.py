"""Benchmarks: cost per physics step of the closed loop against bare mj_step loops.

Figures are ratios measured side by side in one process (the machines are shared and
noisy): each variant runs `repeats` times, interleaved, and the fastest run counts.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Mapping
from dataclasses import replace

import mujoco
import numba
import numpy as np

from benchmarks import qp_solvers
from benchmarks.results import (
    DynamicBench,
    LawLoopsBench,
    LawMapsBench,
    LawsBench,
    Machine,
    ParallelBench,
    SolversBench,
    StartupBench,
)
from controller import forward_kinematics
from controller.compiled import angles_one, ends_one
from controller.laws.base import ControlLaw, LawTable
from controller.laws.cbf import CbfFilter
from controller.laws.lyapunov_compiled import law
from controller.obstacles import addresses
from controller.obstacles.rows import avoidance_one
from sim.choices import Array
from sim.errors import OptionError
from sim.folders import MODELS_DIR
from sim.outcome import REACH_TOLERANCE
from sim.physics import loop
from sim.physics.capi import step
from sim.physics.inverse import InverseDynamics
from sim.physics.loop import DynamicOptions, prepare, simulate_dynamic
from sim.physics.scene import KEYFRAME
from sim.physics.stress import Stress
from sim.scenario import Scenario, load_scenario
from sim.studies.sweep.options import SweepOptions


def fastest(runs: Mapping[str, Callable[[], object]], repeats: int) -> dict[str, float]:
    """The fastest of `repeats` rounds of each run [s], each round every run in turn."""
    best = dict.fromkeys(runs, float("inf"))
    for _ in range(repeats):
        for name, fn in runs.items():
            start = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - start)
    return best


@numba.njit(cache=True, error_model="numpy")
def replay(addresses: np.ndarray, ctrl: Array, torques: Array) -> None:
    """mj_step with the given torques (steps, n), open loop: the benchmark's compiled floor."""
    m, d = addresses[0], addresses[1]
    for k in range(torques.shape[0]):
        for j in range(torques.shape[1]):
            ctrl[j] = torques[k, j]
        step(m, d)


def _law_each(states: Array, table: LawTable, lengths: Array) -> float:
    """`_law_each_compiled` of the law's table, at this process's obstacle kinds."""
    arrays = (table.gains, table.A, table.c, table.Ob, addresses(table.Ob), table.beta)
    return float(_law_each_compiled(states, *arrays, lengths))


@numba.njit(cache=True, error_model="numpy")
def _law_each_compiled(
    states: Array,
    table: Array,
    A: Array,
    c: Array,
    Ob: Array,
    kinds: Array,
    beta: Array,
    lengths: Array,
) -> float:
    """The compiled law at each state (q, w) (r, 2n) in turn, as the physics loop calls it
    (at t = 0)."""
    k, n = beta.shape[0], lengths.shape[0]
    W, gp, gq, wt = np.empty(k), np.empty((k, 2)), np.empty((k, n)), np.empty(Ob.shape[0])
    out, trig, ends, J = np.empty(2 * n), np.empty((n, 2)), np.empty((n, 2)), np.empty((2, n))
    total = 0.0
    for x in states:
        q, w = x[:n], x[n:]
        angles_one(q, trig)
        ends_one(lengths, trig, ends)
        avoidance_one(A, c, Ob, kinds, lengths, ends[n - 1], q, 0.0, trig, ends, W, gp, gq, wt)
        total += law(ends[n - 1], q, w, table, beta, trig, W, gp, gq, J, out)
    return total


def bench_dynamic(scenario: Scenario, t_final: float = 10.0, repeats: int = 3) -> DynamicBench:
    """Per-step cost of the closed loop and of its parts, against bare mj_step.

    The bare loops replay the closed loop's own torques open loop, so that they step
    through the same states and contacts: in Python through the bindings (what a user's
    own loop costs) and compiled (the floor: nothing but MuJoCo's step).

    Args:
        scenario: Scene and controller (its avoidance functions affine).
        t_final: Simulated time per measured run [s]; the closed loop's set-up (the scene
            compiled, a first step through the bindings) is spread over it.
        repeats: Interleaved repetitions; the fastest counts.

    Returns:
        Microseconds per step of each variant and the ratios to the bare step; the
        closed loop's set-up (a run of one step) spread over the run's steps.
    """
    options = DynamicOptions(dt=scenario.dt)
    controller = scenario.controller()
    table = controller.compiled_table()
    if not isinstance(table, LawTable):
        raise OptionError("the benchmark needs the paper's law with its functions compiled")
    n = round(t_final / options.dt)
    reference = simulate_dynamic(
        scenario, controller, t_final, DynamicOptions(dt=options.dt, output_step=options.dt)
    )
    assert reference.tau is not None
    torques = np.ascontiguousarray(reference.tau[:n])
    states = np.ascontiguousarray(np.concatenate((reference.q[:n], reference.w[:n]), axis=1))
    model, data = prepare(scenario, options)
    inverse = InverseDynamics(model)
    geometry = controller.geometry
    start = model.key(KEYFRAME).id
    pointers = np.array([model._address, data._address], np.uint64)

    def bare() -> None:
        mujoco.mj_resetDataKeyframe(model, data, start)
        for k in range(n):
            data.ctrl[:] = torques[k]
            mujoco.mj_step(model, data)

    def bare_compiled() -> None:
        mujoco.mj_resetDataKeyframe(model, data, start)
        replay(pointers, data.ctrl, torques)

    def closed_loop() -> None:
        simulate_dynamic(scenario, controller, t_final, options)

    def closed_loop_setup() -> None:  # a run of one step: what a run costs besides steps
        simulate_dynamic(scenario, controller, options.dt, options)

    def closed_loop_python() -> None:
        _law_in_python(scenario, controller, t_final, options)

    def control_law() -> None:
        lengths = np.array(geometry.lengths)
        _law_each(states, table, lengths)

    j = geometry.joints  # a state is (q, w), j values each

    def control_law_call() -> None:
        for x in states[:: max(1, n // 2000)]:
            controller.evaluate(forward_kinematics(geometry, x[:j]), x[:j], x[j:])

    def inverse_dynamics() -> None:
        for x, tau in zip(states, torques, strict=True):
            inverse.torques(x[:j], x[j:], tau)

    batch = np.repeat(states, max(1, 100_000 // n), axis=0)[:100_000]

    def control_law_batch() -> None:
        controller.evaluate(forward_kinematics(geometry, batch[:, :j]), batch[:, :j], batch[:, j:])

    for check in (bare, bare_compiled):
        check()
        replayed = np.concatenate((data.qpos, data.qvel))
        if not np.allclose(replayed, np.concatenate((reference.q[n], reference.w[n])), atol=1e-6):
            raise RuntimeError("the bare replay did not retrace the closed loop's states")
    control_law()  # compiled on first use (or loaded from the cache): not timed
    runs = {
        "bare_mj_step": bare,
        "bare_mj_step_compiled": bare_compiled,
        "closed_loop": closed_loop,
        "closed_loop_setup": closed_loop_setup,
        "closed_loop_python": closed_loop_python,
        "control_law": control_law,
        "control_law_call": control_law_call,
        "mj_inverse": inverse_dynamics,
        "control_law_batch": control_law_batch,
    }
    best = fastest(runs, repeats)
    us = {name: 1e6 * seconds / n for name, seconds in best.items()}
    us["control_law_call"] = 1e6 * best["control_law_call"] / len(states[:: max(1, n // 2000)])
    us["control_law_batch"] = 1e6 * best["control_law_batch"] / len(batch)
    return DynamicBench(
        scenario=scenario.name,
        avoidance=scenario.variant,
        steps=n,
        contact_steps=len(reference.contacts),
        us_per_step=us,
        closed_loop_over_bare=us["closed_loop"] / us["bare_mj_step"],
        closed_loop_over_compiled_bare=us["closed_loop"] / us["bare_mj_step_compiled"],
        control_law_over_bare=us["control_law"] / us["bare_mj_step"],
        batched_control_law_over_bare=us["control_law_batch"] / us["bare_mj_step"],
        batch_size=len(batch),
    )


# The arms of n links the physics loop is also measured on, to show its cost per link:
# generated MJCF, in Scenario 2's room, each from a start inside its domain.
LINK_SCENARIOS = {
    3: MODELS_DIR / "scenario3.toml",
    5: MODELS_DIR / "examples" / "scenario2-five-links.toml",
}


def bench_links(t_final: float = 10.0, repeats: int = 3) -> dict[int, DynamicBench]:
    """`bench_dynamic` on each arm of `LINK_SCENARIOS`, by its number of links."""
    return {
        links: bench_dynamic(load_scenario(str(path)), t_final, repeats)
        for links, path in LINK_SCENARIOS.items()
    }


def bench_laws(
    scenario: Scenario,
    t_final: float = 10.0,
    repeats: int = 3,
    grid: int = 50,
    map_t_final: float = 10.0,
    workers: int = 2,
) -> LawsBench:
    """Cost per physics step of the CBF law against the paper's law, whole runs, each law
    alone and the physics maps of both.

    Whole runs: each law inside the compiled loop (the CBF law ideal, and under a limit
    of 500 N m a motor: then M and b from MuJoCo and the torque rows at every step) and
    each evaluated by Python at each step of the same loop (the path of a law the loop
    cannot compile). Each law alone at the states of a run: the paper's law compiled
    (`_law_each`), the CBF law compiled (`qp_solvers.cbf_each`, without and with torque
    rows) and its `command` from Python; M and b from the bindings
    (`InverseDynamics.dynamics`). Then the filter's QPs of a run by each of
    `qp_solvers.SOLVERS`, without and with torque rows, and the physics map of each law
    (`bench_law_maps`).

    Returns:
        Microseconds per step (or state) of each and the ratios; for the solvers,
        microseconds per QP and their largest distance to DAQP's answer; the maps' times.
    """
    options = DynamicOptions(dt=scenario.dt)
    paper = scenario.with_law("lyapunov").control_law()
    cbf_scenario = scenario.with_law("cbf")
    cbf = cbf_scenario.control_law()
    table = paper.compiled_table()
    if not isinstance(cbf, CbfFilter) or not isinstance(table, LawTable):
        raise OptionError("--laws needs the paper's law compiled and the CBF law")
    joints = cbf.geometry.joints
    limit = np.full(joints, 500.0)
    limited = DynamicOptions(dt=scenario.dt, stress=Stress(torque_limit=tuple(limit)))
    n = round(t_final / options.dt)
    every = DynamicOptions(dt=options.dt, output_step=options.dt)
    ideal = simulate_dynamic(cbf_scenario, cbf, t_final, every)
    held = simulate_dynamic(cbf_scenario, cbf, t_final, replace(limited, output_step=options.dt))
    if ideal.stop is not None or held.stop is not None:  # every figure is per step of n
        raise OptionError(
            f"--laws times runs that go to t = {t_final:g} s; the CBF law's run of "
            f"{scenario.name} stops before"
        )
    ideal_x, held_x = (
        np.ascontiguousarray(np.concatenate((tr.q[:n], tr.w[:n]), axis=1)) for tr in (ideal, held)
    )
    T_ideal, T_held = (np.ascontiguousarray(tr.t[:n]) for tr in (ideal, held))
    inverse = InverseDynamics(prepare(cbf_scenario, limited)[0])
    dynamics = [inverse.dynamics(x[:joints], x[joints:]) for x in held_x]
    M = np.ascontiguousarray([d[0] for d in dynamics])
    B = np.ascontiguousarray([d[1] for d in dynamics])
    lengths = np.array(paper.geometry.lengths)
    no_rows = (np.zeros((1, 0, 0)), np.zeros((1, 0)), np.zeros(0))

    def whole(s: Scenario, law: ControlLaw, o: DynamicOptions) -> Callable[[], None]:
        return lambda: _ignore(simulate_dynamic(s, law, t_final, o))

    def in_python(s: Scenario, law: ControlLaw, o: DynamicOptions) -> Callable[[], None]:
        return lambda: _law_in_python(s, law, t_final, o)

    def command() -> None:
        for x, t in zip(ideal_x, T_ideal, strict=True):
            q = x[:joints]
            cbf.command(forward_kinematics(cbf.geometry, q), q, x[joints:], None, float(t))

    def mj_dynamics() -> None:
        for x in held_x:
            inverse.dynamics(x[:joints], x[joints:])

    # Compiled on first use (or loaded from the cache): not timed.
    _law_each(ideal_x[:1], table, lengths)
    qp_solvers.cbf_each(cbf.table, ideal_x[:1], T_ideal[:1], *no_rows)
    qp_solvers.cbf_each(cbf.table, held_x[:1], T_held[:1], M, B, limit)
    runs = {
        "lyapunov_compiled": whole(scenario, paper, options),
        "lyapunov_python": in_python(scenario, paper, options),
        "cbf": whole(cbf_scenario, cbf, options),
        "cbf_500_N_m": whole(cbf_scenario, cbf, limited),
        "cbf_python": in_python(cbf_scenario, cbf, options),
        "cbf_python_500_N_m": in_python(cbf_scenario, cbf, limited),
        "lyapunov_law_compiled": lambda: _ignore(_law_each(ideal_x, table, lengths)),
        "cbf_law_compiled": lambda: _ignore(
            qp_solvers.cbf_each(cbf.table, ideal_x, T_ideal, *no_rows)
        ),
        "cbf_law_compiled_500_N_m": lambda: _ignore(
            qp_solvers.cbf_each(cbf.table, held_x, T_held, M, B, limit)
        ),
        "cbf_command": command,
        "mj_dynamics": mj_dynamics,
    }
    # Per step of the whole runs, per state of the laws alone: n of each.
    us = {name: 1e6 * seconds / n for name, seconds in fastest(runs, repeats).items()}
    loop = us["lyapunov_compiled"]
    return LawsBench(
        scenario=scenario.name,
        avoidance=scenario.variant,
        steps=n,
        us_per_step=us,
        cbf_over_lyapunov={"none": us["cbf"] / loop, "500 N m": us["cbf_500_N_m"] / loop},
        python_over_compiled={
            "lyapunov": us["lyapunov_python"] / loop,
            "cbf": us["cbf_python"] / us["cbf"],
            "cbf 500 N m": us["cbf_python_500_N_m"] / us["cbf_500_N_m"],
        },
        qp_solvers=[
            _bench_solvers(cbf_scenario, t_final, torque, repeats) for torque in (None, 500.0)
        ],
        links={
            str(n): bench_law_loops(load_scenario(str(path)), t_final, repeats)
            for n, path in LINK_SCENARIOS.items()
        },
        maps=bench_law_maps(scenario, grid, map_t_final, workers),
        machine=Machine.now(),
    )


def bench_law_loops(scenario: Scenario, t_final: float, repeats: int) -> LawLoopsBench:
    """Each law's compiled closed loop on the scenario's arm, per physics step: the paper's
    law, the CBF law, and the CBF law under motors of 500 N m (torque rows, M and b)."""
    s = scenario.with_variant("clearance")
    joints = s.geometry.joints
    limited = DynamicOptions(dt=s.dt, stress=Stress(torque_limit=(500.0,) * joints))
    options = DynamicOptions(dt=s.dt)
    laws = {name: s.with_law(name) for name in ("lyapunov", "cbf")}

    def whole(name: str, o: DynamicOptions) -> Callable[[], None]:
        law = laws[name].control_law()
        return lambda: _ignore(simulate_dynamic(laws[name], law, t_final, o))

    for name, o in (("lyapunov", options), ("cbf", options), ("cbf", limited)):
        ran = simulate_dynamic(laws[name], laws[name].control_law(), t_final, o)
        if ran.stop is not None:  # every figure is per step of n
            raise OptionError(
                f"--laws times runs that go to t = {t_final:g} s; the {name} law's "
                f"run of {s.name} stops before: {ran.stop}"
            )
    runs = {
        "lyapunov_compiled": whole("lyapunov", options),
        "cbf": whole("cbf", options),
        "cbf_500_N_m": whole("cbf", limited),
    }
    n = round(t_final / s.dt)
    us = {name: 1e6 * seconds / n for name, seconds in fastest(runs, repeats).items()}
    loop = us["lyapunov_compiled"]
    return LawLoopsBench(
        scenario=s.name,
        joints=joints,
        steps=n,
        us_per_step=us,
        cbf_over_lyapunov={"none": us["cbf"] / loop, "500 N m": us["cbf_500_N_m"] / loop},
    )


def bench_law_maps(scenario: Scenario, grid: int, t_final: float, workers: int) -> LawMapsBench:
    """The physics map of the paper's law and of the CBF law on the same cells, one after
    the other on `workers` local processes, each law inside the compiled loop."""
    from sim.studies.sweep.physics import physics_map
    from sim.studies.sweep.plan import map_plan

    options = SweepOptions(grid=grid, t_final=t_final)
    wall, steps, counts = {}, {}, {}
    for name in ("lyapunov", "cbf"):
        start = time.perf_counter()
        mapped = physics_map(map_plan(scenario.with_law(name), options), workers=workers)
        wall[name] = time.perf_counter() - start
        steps[name] = sum(r.steps for r in mapped.runs)
        counts[name] = mapped.counts()
    return LawMapsBench(
        grid=grid,
        t_final=t_final,
        workers=workers,
        cells=len(mapped.runs),
        wall_s={name: round(v, 3) for name, v in wall.items()},
        steps=steps,
        counts=counts,
        cbf_over_lyapunov=wall["cbf"] / wall["lyapunov"],
        cbf_over_lyapunov_per_step=(wall["cbf"] / steps["cbf"])
        / (wall["lyapunov"] / steps["lyapunov"]),
    )


def _bench_solvers(
    scenario: Scenario, t_final: float, torque_limit: float | None, repeats: int
) -> SolversBench:
    """Each solver over the filter's QPs of one run (`qp_solvers.filter_qps`)."""
    qps = qp_solvers.filter_qps(scenario, t_final, torque_limit)
    answers = qp_solvers.solve_all(qps)

    def each(solver: qp_solvers.Solver) -> Callable[[], None]:
        forms = [solver.form(qp) for qp in qps]
        return lambda: _ignore([solver.call(*form) for form in forms])

    best = fastest({name: each(s) for name, s in qp_solvers.SOLVERS.items()}, repeats)
    return SolversBench(
        torque_limit=torque_limit,
        qps=len(qps),
        rows=int(qps[0].G.shape[0]) if qps else 0,
        us_per_qp={name: 1e6 * seconds / max(len(qps), 1) for name, seconds in best.items()},
        max_distance_to_daqp={
            name: float(np.max(np.abs(u - answers["daqp"]), initial=0.0))
            for name, u in answers.items()
        },
    )


def _law_in_python(
    scenario: Scenario, law: ControlLaw, t_final: float, options: DynamicOptions
) -> None:
    """A whole run with the law evaluated in Python at each step, as a user's own
    avoidance function is."""
    loop.COMPILED = False
    try:
        simulate_dynamic(scenario, law, t_final, options)
    finally:
        loop.COMPILED = True


def _ignore(_: object) -> None:
    """A timed call's result, dropped."""


def bench_startup(scenario: str = "scenario2", repeats: int = 3) -> StartupBench:
    """Wall time of `python -m sim run SCENARIO --mode dynamic`, start-up included.

    Cold: numba's cache in an empty folder, so every compiled function is compiled;
    warm: the project's own cache (the fastest of `repeats`).
    """
    argv = [sys.executable, "-m", "sim", "run", scenario, "--mode", "dynamic"]

    def wall(env: dict[str, str]) -> float:
        start = time.perf_counter()
        subprocess.run(argv, env=env, check=True, capture_output=True)
        return time.perf_counter() - start

    with tempfile.TemporaryDirectory() as empty:
        cold = wall({**os.environ, "NUMBA_CACHE_DIR": empty})
    warm = min(wall(dict(os.environ)) for _ in range(max(1, repeats)))
    return StartupBench("python " + " ".join(argv[1:]), cold, warm)


def bench_parallel(scenario: Scenario, tasks: int = 8, t_final: float = 2.0) -> ParallelBench:
    """Throughput of independent dynamic runs on 1 and 2 local worker processes.

    Args:
        scenario: What each run simulates (mass factors 0.9..1.1 make the runs differ).
        tasks: Runs per measurement.
        t_final: Simulated time per run [s].

    Returns:
        Runs per second per worker count and the scaling efficiency rate_2 / (2 rate_1).
    """
    from sim.studies.judged_runs import own_cell, run_cells

    cells = [own_cell(scenario, Stress(mass_scale=float(m))) for m in np.linspace(0.9, 1.1, tasks)]
    rate = {}
    for workers in (1, 2):
        start = time.perf_counter()
        run_cells(scenario, cells, t_final, REACH_TOLERANCE, workers, chunk=1)
        rate[workers] = tasks / (time.perf_counter() - start)
    runs_per_second = {str(k): v for k, v in rate.items()}
    return ParallelBench(tasks, t_final, runs_per_second, rate[2] / (2 * rate[1]))
