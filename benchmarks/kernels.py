"""The kernel door's cost: laws from files, compiled, against the built-in law.

Each figure is a closed-loop step on MuJoCo, net of a run's set-up (a run of one step),
the fastest of a few interleaved repetitions, in one process:

- the paper's law given as a file kernel (`models/examples/paper_kernel.py`: the
  built-in's own kernel functions and data, through a user's file) against the built-in
  `lyapunov` law on Scenario 2 (clearance): the door's own cost;
- the joint PD of `models/examples/joint_pd.py`, compiled (`CompiledJointPD`) and in
  Python (`JointPD`), against the paper's built-in law on Scenario 1 (clearance);
- the first dynamic run from the command line with numba's cache empty and full
  (`bench_startup`): the difference is what a fresh install compiles.
"""

from __future__ import annotations

import time

from benchmarks.physics import bench_startup
from benchmarks.results import KernelsBench
from benchmarks.targets import TARGETS
from sim.folders import MODELS_DIR
from sim.physics.loop import DynamicOptions, simulate_dynamic
from sim.scenario import Scenario, load_scenario

EXAMPLES = MODELS_DIR / "examples"


def bench_kernels(t_final: float = 30.0, repeats: int = 3) -> KernelsBench:
    """The closed loops of the cases of the module docstring, per step [us].

    Args:
        t_final: Simulated time per measured run [s].
        repeats: Interleaved repetitions; the fastest counts.
    """
    two = load_scenario("scenario2").with_variant("clearance")
    one = load_scenario("scenario1").with_variant("clearance")
    cases = {
        "paper_built_in_scenario2": two,
        "paper_file_kernel_scenario2": two.with_law(f"{EXAMPLES / 'paper_kernel.py'}:PaperKernel"),
        "paper_built_in_scenario1": one,
        "joint_pd_kernel_scenario1": one.with_law(f"{EXAMPLES / 'joint_pd.py'}:CompiledJointPD"),
        "joint_pd_python_scenario1": one.with_law(f"{EXAMPLES / 'joint_pd.py'}:JointPD"),
    }
    best = dict.fromkeys(cases, float("inf"))
    steps = {}
    for _ in range(max(1, repeats)):
        for name, scenario in cases.items():
            us, steps[name] = _per_step(scenario, t_final)
            best[name] = min(best[name], us)
    startup = bench_startup()
    return KernelsBench(
        t_final=t_final,
        steps=steps,
        us_per_step=best,
        file_kernel_over_built_in=best["paper_file_kernel_scenario2"]
        / best["paper_built_in_scenario2"],
        compiled_joint_pd_over_paper=best["joint_pd_kernel_scenario1"]
        / best["paper_built_in_scenario1"],
        python_joint_pd_over_paper=best["joint_pd_python_scenario1"]
        / best["paper_built_in_scenario1"],
        first_run_cold_s=startup.cold_s,
        first_run_warm_s=startup.warm_s,
    )


def _per_step(scenario: Scenario, t_final: float) -> tuple[float, int]:
    """One run's time per step net of a one-step run's, and its steps."""
    law = scenario.control_law()
    options = DynamicOptions(dt=scenario.dt)
    simulate_dynamic(scenario, law, options.dt, options)  # compiled or loaded: not timed
    start = time.perf_counter()
    simulate_dynamic(scenario, law, options.dt, options)
    setup = time.perf_counter() - start
    start = time.perf_counter()
    trajectory = simulate_dynamic(scenario, law, t_final, options)
    run = time.perf_counter() - start
    steps = round(float(trajectory.t[-1]) / options.dt)
    return 1e6 * (run - setup) / max(1, steps), steps


def print_kernels(r: KernelsBench) -> None:
    """The figures and their targets, one line each."""
    us = r.us_per_step
    print(
        f"closed loop per step, {r.t_final:g} s runs: Scenario 2 (clearance), the paper's "
        f"law {us['paper_built_in_scenario2']:.2f} us built in, "
        f"{us['paper_file_kernel_scenario2']:.2f} us as a file kernel "
        f"= {r.file_kernel_over_built_in:.3f}x"
    )
    print(
        f"Scenario 1 (clearance): the paper's law {us['paper_built_in_scenario1']:.2f} us, "
        f"the joint PD from a file compiled {us['joint_pd_kernel_scenario1']:.2f} us "
        f"= {r.compiled_joint_pd_over_paper:.2f}x, in Python "
        f"{us['joint_pd_python_scenario1']:.2f} us = {r.python_joint_pd_over_paper:.2f}x"
    )
    compile_s = r.first_run_cold_s - r.first_run_warm_s
    print(
        f"run --mode dynamic from the command line: {r.first_run_cold_s:.2f} s with "
        f"numba's cache empty, {r.first_run_warm_s:.2f} s full: {compile_s:.2f} s compiling"
    )
    for key, value in (
        ("file_kernel", r.file_kernel_over_built_in),
        ("compiled_joint_pd", r.compiled_joint_pd_over_paper),
        ("first_run_compile", compile_s),
    ):
        print(TARGETS[key].verdict(value))
