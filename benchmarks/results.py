"""What each benchmark measured, as typed values; `bench --json` writes them field by
field in this order (`sim.outputs.files.write_json`).

Times in seconds unless a field says otherwise (`_us`: microseconds, `_ms`:
milliseconds); a ratio is the first time over the second, measured side by side.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from sim.choices import Variant
from sim.outputs.report import SolverSettings


@dataclass(frozen=True)
class Machine:
    """Where a benchmark ran.

    Attributes:
        cpus: CPUs the process may use.
        load_1min: The 1-minute load average when it ended (NaN where none is known).
    """

    cpus: int
    load_1min: float

    @classmethod
    def now(cls) -> Machine:
        """The CPUs this process may use and the 1-minute load now."""
        affinity = hasattr(os, "sched_getaffinity")
        cpus = len(os.sched_getaffinity(0)) if affinity else os.cpu_count()
        load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
        return cls(cpus or 1, round(load, 2))


@dataclass(frozen=True)
class DynamicBench:
    """The closed loop's cost per physics step and its parts' (`bench_dynamic`).

    Attributes:
        scenario: Its name.
        avoidance: Its variant.
        steps: Physics steps per measured run.
        contact_steps: Of them, steps with a contact.
        us_per_step: Each variant's cost [us per step, or per state for the law's;
            the closed loop's set-up spread over `steps`].
        closed_loop_over_bare: The closed loop over a Python loop of bare mj_step.
        closed_loop_over_compiled_bare: The closed loop over a compiled loop of bare steps.
        control_law_over_bare: The compiled law on one state over a bare step.
        batched_control_law_over_bare: The law per state of a batch over a bare step.
        batch_size: States of that batch.
    """

    scenario: str
    avoidance: str
    steps: int
    contact_steps: int
    us_per_step: dict[str, float]
    closed_loop_over_bare: float
    closed_loop_over_compiled_bare: float
    control_law_over_bare: float
    batched_control_law_over_bare: float
    batch_size: int


@dataclass(frozen=True)
class SolversBench:
    """Each QP solver on the CBF filter's QPs of one run (`bench_laws`).

    Attributes:
        torque_limit: The run's limit [N m], None for none (no torque rows).
        qps: QPs where the nominal u breaks a row.
        rows: Rows of each.
        us_per_qp: Per solver [us].
        max_distance_to_daqp: Per solver, the largest |u - u_daqp| [rad/s^2].
    """

    torque_limit: float | None
    qps: int
    rows: int
    us_per_qp: dict[str, float]
    max_distance_to_daqp: dict[str, float]


@dataclass(frozen=True)
class LawMapsBench:
    """The physics maps of the paper's law and of the CBF law (`bench_law_maps`).

    Attributes:
        grid: Cells per axis.
        t_final: End of each run [s].
        workers: Processes of the local pool.
        cells: Cells inside the domain, each a run.
        wall_s: By law ("lyapunov", "cbf") [s].
        steps: Physics steps of all runs, by law (each run's own, early stops included).
        counts: Runs per outcome, by law.
        cbf_over_lyapunov: The CBF law's map over the paper's law's, wall time.
        cbf_over_lyapunov_per_step: The same per physics step.
    """

    grid: int
    t_final: float
    workers: int
    cells: int
    wall_s: dict[str, float]
    steps: dict[str, int]
    counts: dict[str, dict[str, int]]
    cbf_over_lyapunov: float
    cbf_over_lyapunov_per_step: float


@dataclass(frozen=True)
class LawLoopsBench:
    """Both laws' compiled closed loops on one arm (`bench_law_loops`).

    Attributes:
        scenario: Its name.
        joints: The arm's.
        steps: Physics steps per run.
        us_per_step: The paper's law, the CBF law, the CBF law at 500 N m [us per step].
        cbf_over_lyapunov: The CBF law's loop over the paper's, by torque limit ("none",
            "500 N m").
    """

    scenario: str
    joints: int
    steps: int
    us_per_step: dict[str, float]
    cbf_over_lyapunov: dict[str, float]


@dataclass(frozen=True)
class LawsBench:
    """The CBF law's cost per physics step against the paper's law (`bench_laws`).

    Attributes:
        scenario: Its name.
        avoidance: Its variant.
        steps: Physics steps per run.
        us_per_step: Per law and way of running it, whole runs [us per step], and each
            law alone at the states of a run [us per state].
        cbf_over_lyapunov: The CBF law's compiled loop over the paper's law's, by torque
            limit ("none", "500 N m").
        python_over_compiled: Each law evaluated by Python at each step of the loop over
            the same law inside it ("lyapunov", "cbf", "cbf 500 N m").
        qp_solvers: The solvers on the filter's QPs, without and with torque rows.
        links: Both laws' loops on arms of more links, by number of links ("3").
        maps: The physics maps of both laws.
        machine: Where it ran.
    """

    scenario: str
    avoidance: str
    steps: int
    us_per_step: dict[str, float]
    cbf_over_lyapunov: dict[str, float]
    python_over_compiled: dict[str, float]
    qp_solvers: list[SolversBench]
    links: dict[str, LawLoopsBench]
    maps: LawMapsBench
    machine: Machine


@dataclass(frozen=True)
class StartupBench:
    """Wall time of one dynamic run from the command line, start-up included.

    Attributes:
        command: The command line timed.
        cold_s: Numba's cache empty [s].
        warm_s: Numba's cache full [s].
    """

    command: str
    cold_s: float
    warm_s: float


@dataclass(frozen=True)
class ParallelBench:
    """Independent dynamic runs on 1 and 2 worker processes.

    Attributes:
        tasks: Runs per measurement.
        t_final: Simulated time per run [s].
        runs_per_second: By worker count ("1", "2") [1/s].
        scaling_efficiency: rate on 2 / (2 rate on 1).
    """

    tasks: int
    t_final: float
    runs_per_second: dict[str, float]
    scaling_efficiency: float


@dataclass(frozen=True)
class RenderBench:
    """The video pipeline against bare renders of the same frames (`bench_render`).

    Attributes:
        frames: Frames per pass.
        width: Frame width [px].
        height: Frame height [px].
        bare_fps: Bare renders [frames/s].
        pipeline_fps: Render, trail, text and encoding [frames/s].
        ratio: Pipeline time over bare time.
        with_physics_fps: The pipeline with the simulation between frames [frames/s].
        with_physics_ratio: That time over bare time.
    """

    frames: int
    width: int
    height: int
    bare_fps: float
    pipeline_fps: float
    ratio: float
    with_physics_fps: float
    with_physics_ratio: float


@dataclass(frozen=True)
class BatchedTolerances(SolverSettings):
    """The batched integrator's tolerances.

    Attributes:
        settle: Whether it stops settled states early.
    """

    settle: bool


@dataclass(frozen=True)
class MapTiming:
    """The batched map (`bench_sweep`).

    Attributes:
        points: States.
        wall_s: Its wall time [s].
        per_trajectory_ms: Per state [ms].
        counts: Runs per outcome.
        steps_mean: Mean integrator steps per state.
        peak_rss_MiB: Peak resident memory of the process after it [MiB].
    """

    points: int
    wall_s: float
    per_trajectory_ms: float
    counts: dict[str, int]
    steps_mean: float
    peak_rss_MiB: float


@dataclass(frozen=True)
class Disagreement:
    """A start whose batched outcome differs from the tight reference's.

    Attributes:
        theta_deg: Its joint angles [deg].
        batched: The batch's outcome.
        reference: The tight reference's.
    """

    theta_deg: list[float]
    batched: str
    reference: str


@dataclass(frozen=True)
class SampleTiming:
    """The seeded sample of the map's states run one by one (`bench_sweep`).

    Attributes:
        points: States in the sample.
        seed: Its seed.
        reference_wall_s: Per-start LSODA at the tight tolerances [s].
        reference_per_trajectory_ms: Per state [ms].
        matched_reference_wall_s: Per-start LSODA at the batch's tolerances [s].
        matched_reference_per_trajectory_ms: Per state [ms].
        matched_reference_outcome_agreement: Its outcomes' share equal to the tight ones'.
        batched_alone_wall_s: The sample integrated by the batch on its own [s].
        reference_counts: The tight reference's runs per outcome.
        outcome_agreement: Share of the map's outcomes equal to the tight reference's.
        disagreements: Where they differ.
        time_to_reach_max_diff_s: Largest difference in time to reach, None if none
            reached in both [s].
        final_state_max_diff: Largest difference of the final states (batch alone).
        final_state_median_diff: Their median difference.
    """

    points: int
    seed: int
    reference_wall_s: float
    reference_per_trajectory_ms: float
    matched_reference_wall_s: float
    matched_reference_per_trajectory_ms: float
    matched_reference_outcome_agreement: float
    batched_alone_wall_s: float
    reference_counts: dict[str, int]
    outcome_agreement: float
    disagreements: list[Disagreement]
    time_to_reach_max_diff_s: float | None
    final_state_max_diff: float
    final_state_median_diff: float


@dataclass(frozen=True)
class UsersFunctionsTiming:
    """The map's sample with the scenario's avoidance functions as a user's own, which
    NumPy evaluates at the points the compiled integrator asks for (`bench_sweep`).

    Attributes:
        points: States.
        compiled_wall_s: The sample with the functions compiled [s].
        users_wall_s: With them as a user's own [s].
        users_over_compiled: The second over the first.
        outcomes_equal: Whether the two give the same outcomes.
        final_state_max_diff: Their largest difference of final states.
    """

    points: int
    compiled_wall_s: float
    users_wall_s: float
    users_over_compiled: float
    outcomes_equal: bool
    final_state_max_diff: float


@dataclass(frozen=True)
class MapBench:
    """A batched kinematic map against per-start LSODA runs (`bench_sweep`).

    Attributes:
        scenario: Its name.
        avoidance: Its variant.
        t_final: End of each run [s].
        batched: The batched integrator.
        reference: The tight per-start reference.
        matched_reference: The per-start runs at the batch's tolerances.
        map: The map's timing.
        sample: The sample's timings and agreement.
        speedup_per_trajectory: Per-start LSODA at the same tolerance over the map, per
            state.
        speedup_sample_alone: The same on the sample alone, like for like: the batch
            to t_final without settling, as LSODA runs.
        speedup_per_trajectory_against_tight: The tight reference over the map, per state.
        users_functions: The sample with a user's own avoidance functions.
        machine: Where it ran.
    """

    scenario: str
    avoidance: str
    t_final: float
    batched: BatchedTolerances
    reference: SolverSettings
    matched_reference: SolverSettings
    map: MapTiming
    sample: SampleTiming
    speedup_per_trajectory: float
    speedup_sample_alone: float
    speedup_per_trajectory_against_tight: float
    users_functions: UsersFunctionsTiming
    machine: Machine


@dataclass(frozen=True)
class BatchTiming:
    """The runs of a physics map stepped as one `mujoco.batch.Batch` (`batch_way`).

    Attributes:
        wall_s: Wall time [s].
        steps: Physics steps taken.
        law_s: Of the wall time, in the vectorised law [s].
    """

    wall_s: float
    steps: int
    law_s: float


@dataclass(frozen=True)
class BatchWay:
    """The physics map's other way, one `mujoco.batch.Batch`: a lower bound.

    Attributes:
        threads: Threads of the batch.
        steps: Physics steps taken.
        wall_s: Its wall time [s].
        law_s: Of it, in the vectorised law [s].
        over_local: Its wall time over the local pool's.
    """

    threads: int
    steps: int
    wall_s: float
    law_s: float
    over_local: float


@dataclass(frozen=True)
class PhysicsMapBench:
    """A physics map against its floor, on 1 and more processes and on Dask.

    Attributes:
        scenario: Its name.
        avoidance: Its variant.
        grid: Cells per axis.
        cells: Cells inside the domain, each a run.
        t_final: End of each run [s].
        workers: Processes of the local pool.
        steps: Physics steps of all runs.
        bare_mj_step_us: A bare step [us].
        floor_s: steps x bare step / workers [s].
        wall_s: By "1", the workers' count and "dask" [s].
        over_floor: The map on `workers` processes over the floor.
        scaling_efficiency: wall on 1 / (workers x wall on workers).
        dask_over_local: The LocalCluster's wall over the local pool's.
        mujoco_batch: The other way.
        counts: Runs per outcome.
        machine: Where it ran.
    """

    scenario: str
    avoidance: str
    grid: int
    cells: int
    t_final: float
    workers: int
    steps: int
    bare_mj_step_us: float
    floor_s: float
    wall_s: dict[str, float]
    over_floor: float
    scaling_efficiency: float
    dask_over_local: float
    mujoco_batch: BatchWay
    counts: dict[str, int]
    machine: Machine


@dataclass(frozen=True)
class KernelsBench:
    """Laws through the kernel door against the built-in law (`benchmarks.kernels`).

    Attributes:
        t_final: Simulated time per run [s].
        steps: Physics steps of each case's run.
        us_per_step: Each case's closed-loop step, net of set-up [us].
        file_kernel_over_built_in: The paper's law as a file kernel over the built-in.
        compiled_joint_pd_over_paper: The compiled joint PD over the paper's law.
        python_joint_pd_over_paper: The joint PD in Python over the paper's law.
        first_run_cold_s, first_run_warm_s: `run --mode dynamic` from the command line,
            numba's cache empty and full [s].
    """

    t_final: float
    steps: dict[str, int]
    us_per_step: dict[str, float]
    file_kernel_over_built_in: float
    compiled_joint_pd_over_paper: float
    python_joint_pd_over_paper: float
    first_run_cold_s: float
    first_run_warm_s: float


@dataclass(frozen=True)
class DefaultBench:
    """What `python -m benchmarks` measures without a flag (`bench --json`).

    Attributes:
        dynamic: The closed loop on the scenario, by avoidance variant.
        links: The closed loop on arms of more links, by number of links ("3").
        startup: A dynamic run from the command line, start-up included.
        render: The video pipeline.
        parallel: Independent dynamic runs on 1 and 2 processes.
    """

    dynamic: dict[Variant, DynamicBench]
    links: dict[str, DynamicBench]
    startup: StartupBench
    render: RenderBench
    parallel: ParallelBench
