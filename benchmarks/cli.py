"""`python -m benchmarks`: the benchmarks (`benchmarks`), each a ratio measured side by
side, printed with their targets met or missed."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from benchmarks.results import DefaultBench, DynamicBench
from sim.cli import Parser, guarded
from sim.cli.args import at_least, check_workers, positive_float
from sim.errors import OptionError

# A map's cells per axis and run length [s] for --laws and --physics-map, unless given.
MAP_GRID, MAP_T_FINAL = 50, 10.0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    return guarded(lambda: measure(parser().parse_args(argv)), debug="--debug" in argv)


def parser() -> argparse.ArgumentParser:
    """The flags of `python -m benchmarks`."""
    p = Parser(
        prog="python -m benchmarks",
        description="the benchmarks: the physics loop, the laws, the maps, with targets",
    )
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    p.add_argument("scenario", nargs="?", default="scenario2", help="default scenario2")
    p.add_argument("--json", type=Path, help="write the figures here too")
    what = p.add_mutually_exclusive_group()
    what.add_argument(
        "--laws",
        action="store_true",
        help="instead: the CBF law's cost per step and map against the paper's law "
        "(clearance variant)",
    )
    what.add_argument(
        "--map",
        action="store_true",
        help="instead: a batched kinematic map against per-start solve_ivp runs",
    )
    what.add_argument(
        "--physics-map",
        action="store_true",
        help="instead: a physics map against its floor, its scaling, Dask, mujoco.batch",
    )
    p.add_argument(
        "--avoidance",
        choices=("paper", "clearance"),
        help="--map, --physics-map: the variant (default the scenario's)",
    )
    p.add_argument(
        "--points", type=at_least(1), default=10_000, help="--map: states (default 10000)"
    )
    p.add_argument(
        "--sample",
        type=at_least(1),
        default=200,
        help="--map: states run one by one for the reference (default 200)",
    )
    p.add_argument("--seed", type=at_least(0), default=0, help="--map: of the sample")
    what.add_argument(
        "--kernels",
        action="store_true",
        help="instead: laws from files through the kernel door (the paper's law, a joint "
        "PD) against the built-in law, and what a first dynamic run compiles",
    )
    obstacles = "instead: the paper's law with a box, fixed and moving, against a disc"
    what.add_argument("--obstacles", action="store_true", help=obstacles)
    what.add_argument(
        "--viewer",
        action="store_true",
        help="instead: the browser viewer's page weight and start-up in headless Chromium",
    )
    what.add_argument(
        "--sizing",
        action="store_true",
        help="instead: a 1000 x 1000 physics map and 10^6-start sampled maps sized from "
        "costs measured now",
    )
    p.add_argument(
        "--grid",
        type=at_least(1),
        help="--physics-map, --laws: cells per axis (default 50); --sizing: of the sized "
        "map (default 1000)",
    )
    p.add_argument(
        "--t-final",
        type=positive_float,
        help="--physics-map, --laws: each map run's length [s] (default 10); --sizing: "
        "every run's (default 40)",
    )
    p.add_argument(
        "--workers",
        type=at_least(1),
        default=2,
        help="--physics-map, --laws, --sizing: the maps' processes (default 2)",
    )
    return p


def measure(args: argparse.Namespace) -> int:
    """Measure and print; 0 on success."""
    from benchmarks.physics import bench_dynamic, bench_links, bench_parallel, bench_startup
    from benchmarks.render import bench_render
    from benchmarks.targets import TARGETS
    from sim.choices import VARIANTS
    from sim.outputs.files import check_writable, write_json
    from sim.scenario import load_scenario

    if args.json:
        check_writable(args.json)
    scenario = load_scenario(args.scenario)
    if args.avoidance is not None:
        if not (args.map or args.physics_map or args.sizing):
            raise OptionError("--avoidance: for --map, --physics-map and --sizing only")
        scenario = scenario.with_variant(args.avoidance)
    if args.kernels:
        from benchmarks.kernels import bench_kernels, print_kernels

        what = "--kernels times its own scenes (Scenarios 1 and 2, clearance) and runs"
        return _own_bench(args, what, bench_kernels, print_kernels)
    if args.obstacles:
        from benchmarks.obstacles import bench_obstacles, print_obstacles

        what = "--obstacles times its own scenes (benchmarks/obstacle_scenes.toml)"
        return _own_bench(args, what, bench_obstacles, print_obstacles)
    if args.viewer:
        from benchmarks.viewer import bench_viewer, print_viewer

        what = "--viewer times the committed Scenario 2 replay and its live view"
        return _own_bench(args, what, bench_viewer, print_viewer)
    if args.sizing:
        return _sizing(scenario.with_variant(args.avoidance or "clearance"), args)
    if args.laws:
        return _laws(scenario.with_variant("clearance"), args)
    if args.map:
        return _map(scenario, args)
    if args.physics_map:
        return _physics_map(scenario, args)
    # First, as `stress` runs them: from a process whose numba threads have not started,
    # whose worker processes fork (`sim.studies.parallel`).
    parallel = bench_parallel(scenario)
    dynamic = {v: bench_dynamic(scenario.with_variant(v)) for v in VARIANTS}
    links = bench_links()
    for result in [*dynamic.values(), *links.values()]:
        _print_dynamic(result)
    startup = bench_startup(args.scenario)
    print(
        f"{startup.command}: {startup.warm_s:.2f} s wall with numba's cache warm, "
        f"{startup.cold_s:.2f} s cold (every compiled function compiled)"
    )
    clearance = dynamic["clearance"]
    loops = {
        "closed_loop_clearance": clearance,
        "closed_loop_paper": dynamic["paper"],
        **{f"closed_loop_{n}_links": r for n, r in links.items()},
    }
    for key, r in loops.items():  # each against the Python bare loop, and the limit
        print(
            f"{TARGETS[key].verdict(r.closed_loop_over_bare)}; against the limit, a "
            f"compiled loop of bare steps: {r.closed_loop_over_compiled_bare:.3g}x"
        )
    for key, value in (
        ("control_law", clearance.us_per_step["control_law"]),
        ("control_law_batch", clearance.us_per_step["control_law_batch"]),
        ("run_warm", startup.warm_s),
    ):
        print(TARGETS[key].verdict(value))
    video = bench_render(scenario)
    print(
        f"render {video.width}x{video.height}, {video.frames} frames: bare renders "
        f"{video.bare_fps:.0f} fps, pipeline (trail, text, encode) {video.pipeline_fps:.0f}"
        f" fps = {video.ratio:.2f}x; with the physics between frames "
        f"{video.with_physics_fps:.0f} fps = {video.with_physics_ratio:.2f}x"
    )
    rate = parallel.runs_per_second
    print(
        f"independent dynamic runs ({parallel.tasks} of {parallel.t_final:g} s): "
        f"{rate['1']:.2f} runs/s on 1 worker, {rate['2']:.2f} on 2, "
        f"scaling efficiency {parallel.scaling_efficiency:.2f}"
    )
    if args.json:
        document = DefaultBench(
            dynamic=dynamic,
            links={str(n): result for n, result in links.items()},
            startup=startup,
            render=video,
            parallel=parallel,
        )
        write_json(args.json, document)
    return 0


def _own_scenes(args: argparse.Namespace, what: str) -> None:
    """Refuse a scenario, --grid or --t-final for a benchmark of its own scenes."""
    if args.scenario != "scenario2" or args.grid is not None or args.t_final is not None:
        raise OptionError(f"{what}; allowed: no scenario, no --grid, no --t-final")


def _own_bench(
    args: argparse.Namespace, what: str, bench: Callable[[], Any], show: Callable[[Any], None]
) -> int:
    """A benchmark of its own scenes: measured, printed (and written)."""
    from sim.outputs.files import write_json

    _own_scenes(args, what)
    r = bench()
    show(r)
    if args.json is not None:
        write_json(args.json, r)
    return 0


def _laws(scenario: Any, args: argparse.Namespace) -> int:
    """The CBF law's cost per step and map against the paper's law, printed (and written)."""
    from benchmarks.physics import bench_laws
    from benchmarks.qp_solvers import missing_solvers
    from benchmarks.targets import TARGETS
    from sim.outputs.files import write_json

    if missing := missing_solvers():
        raise OptionError(
            f"--laws compares QP solvers and needs {', '.join(missing)}; allowed: "
            "with the development dependencies installed (pip install -e '.[dev]')"
        )
    grid, t_final = _map_size(scenario, args, MAP_GRID, MAP_T_FINAL)
    r = bench_laws(scenario, grid=grid, map_t_final=t_final, workers=args.workers)
    us = r.us_per_step
    print(
        f"control laws on the physics loop, {r.scenario} ({r.avoidance}), {r.steps} steps "
        f"(fastest of 3, same process; {r.machine.cpus} CPUs, load {r.machine.load_1min})"
    )
    for key, label in (
        ("lyapunov_compiled", "paper's law, compiled loop"),
        ("lyapunov_python", "paper's law, evaluated in Python"),
        ("cbf", "CBF law, compiled loop"),
        ("cbf_500_N_m", "  the same, 500 N m: torque rows, M and b"),
        ("cbf_python", "CBF law, evaluated in Python"),
        ("cbf_python_500_N_m", "  the same, 500 N m"),
    ):
        ratio = us[key] / us["lyapunov_compiled"]
        print(f"  {label:44} {us[key]:8.2f} us/step   {ratio:6.2f}x")
    print("each law alone, at the states of a run")
    for key, label in (
        ("lyapunov_law_compiled", "paper's law, compiled"),
        ("cbf_law_compiled", "CBF law, compiled (rows and QP)"),
        ("cbf_law_compiled_500_N_m", "  the same, with torque rows"),
        ("cbf_command", "CBF law's command, a call from Python"),
        ("mj_dynamics", "M and b for the torque rows, bindings"),
    ):
        ratio = us[key] / us["lyapunov_law_compiled"]
        print(f"  {label:44} {us[key]:8.2f} us/state  {ratio:6.2f}x")
    python = r.python_over_compiled
    print(
        f"evaluated in Python at each step over inside the compiled loop: the paper's law "
        f"{python['lyapunov']:.2f}x, the CBF law {python['cbf']:.2f}x, "
        f"{python['cbf 500 N m']:.2f}x at 500 N m"
    )
    print(TARGETS["cbf_loop"].verdict(r.cbf_over_lyapunov["none"]))
    print(TARGETS["cbf_loop_500_N_m"].verdict(r.cbf_over_lyapunov["500 N m"]))
    for links, loops in r.links.items():
        us_n = loops.us_per_step
        print(
            f"{links} links ({loops.scenario}), compiled loops: the paper's law "
            f"{us_n['lyapunov_compiled']:.2f} us/step, the CBF law {us_n['cbf']:.2f}, "
            f"{us_n['cbf_500_N_m']:.2f} at 500 N m"
        )
        if links == "5":  # the targets are set on the longest arm; 3 links show the trend
            print(TARGETS["cbf_loop_5_links"].verdict(loops.cbf_over_lyapunov["none"]))
            print(TARGETS["cbf_loop_5_links_500_N_m"].verdict(loops.cbf_over_lyapunov["500 N m"]))
        else:
            over = loops.cbf_over_lyapunov
            print(
                f"  the CBF law's over the paper's: {over['none']:.2f}x, "
                f"{over['500 N m']:.2f}x at 500 N m"
            )
    m = r.maps
    print(
        f"physics maps, {m.grid} x {m.grid}, {m.cells} cells, t = 0..{m.t_final:g} s, "
        f"{m.workers} workers, one of each: the paper's law {m.wall_s['lyapunov']:.1f} s "
        f"({m.steps['lyapunov']} steps), the CBF law {m.wall_s['cbf']:.1f} s "
        f"({m.steps['cbf']} steps): {m.cbf_over_lyapunov_per_step:.2f}x per step"
    )
    print(TARGETS["cbf_physics_map"].verdict(m.cbf_over_lyapunov))
    for qp in r.qp_solvers:
        limit = "no limit" if qp.torque_limit is None else f"{qp.torque_limit:g} N m"
        print(
            f"the filter's QPs at {limit} where u_nom breaks a row: {qp.qps} of "
            f"{qp.rows} rows, each solver called directly from Python"
        )
        for name, us_qp in qp.us_per_qp.items():
            ratio = us_qp / qp.us_per_qp["daqp"]
            distance = qp.max_distance_to_daqp[name]
            print(
                f"  {name:14} {us_qp:7.2f} us/QP {ratio:6.2f}x DAQP's, "
                f"largest |u - u_daqp| {distance:.1e}"
            )
    if args.json is not None:
        write_json(args.json, r)
    return 0


def _map(scenario: Any, args: argparse.Namespace) -> int:
    """The batched kinematic map against per-start LSODA, printed (and written)."""
    from benchmarks.maps import bench_sweep
    from benchmarks.targets import TARGETS
    from sim.outputs.files import write_json

    if not scenario.batched:
        raise OptionError(
            f"--map times the paper's batched integrator; --law {scenario.law_label} "
            "integrates one start at a time"
        )
    r = bench_sweep(scenario, args.points, args.sample, args.seed)
    m, s, u = r.map, r.sample, r.users_functions
    tight = r.speedup_per_trajectory_against_tight
    print(
        f"{r.scenario} ({r.avoidance}): map of {m.points} in {m.wall_s:.2f} s "
        f"({m.per_trajectory_ms:.3f} ms each, peak RSS {m.peak_rss_MiB:.0f} MiB); "
        f"per-start LSODA at the same tolerance {s.matched_reference_per_trajectory_ms:.1f}"
        f" ms each: {r.speedup_per_trajectory:.0f}x per trajectory with early settling "
        f"(tight LSODA {s.reference_per_trajectory_ms:.0f} ms: {tight:.0f}x);"
        f" outcomes agree with the tight reference on "
        f"{100 * s.outcome_agreement:.1f}% of {s.points}"
    )
    print(
        f"like for like, the {s.points} to t = {r.t_final:g} s without settling: "
        f"{s.batched_alone_wall_s:.3f} s as one batch, {s.matched_reference_wall_s:.1f} s "
        f"by per-start LSODA: {r.speedup_sample_alone:.0f}x"
    )
    print(
        f"a user's own avoidance functions (NumPy evaluating them at the points the "
        f"compiled integrator asks for): the {u.points} in {u.users_wall_s:.3f} s, "
        f"{u.users_over_compiled:.1f}x the compiled functions' {u.compiled_wall_s:.3f} s, "
        f"{'the same' if u.outcomes_equal else 'OTHER'} outcomes"
    )
    for key, value in (
        ("map_10k", m.per_trajectory_ms * 10),  # [s] for 10,000 starts at this rate
        ("map_speedup", r.speedup_per_trajectory),
        ("map_speedup_like_for_like", r.speedup_sample_alone),
        ("map_agreement", 100 * s.outcome_agreement),
    ):
        print(TARGETS[key].verdict(value))
    if args.json is not None:
        write_json(args.json, r)
    return 0


def _physics_map(scenario: Any, args: argparse.Namespace) -> int:
    """A physics map against its floor, its scaling and the other ways, printed."""
    from benchmarks.maps import bench_physics
    from benchmarks.targets import TARGETS
    from sim.outputs.files import write_json

    grid, t_final = _map_size(scenario, args, MAP_GRID, MAP_T_FINAL)
    r = bench_physics(scenario, grid, t_final, args.workers)
    wall = r.wall_s
    print(
        f"{r.scenario} ({r.avoidance}) physics map, {r.cells} cells, t = 0.."
        f"{t_final:g} s, {r.steps} physics steps; floor {r.floor_s:.1f} s (bare "
        f"mj_step {r.bare_mj_step_us:.2f} us on {r.workers} workers); wall "
        f"{wall['1']:.1f} s on 1, {wall[str(r.workers)]:.1f} s on {r.workers}, "
        f"{wall['dask']:.1f} s on Dask"
    )
    print(TARGETS["physics_map_over_floor"].verdict(r.over_floor))
    print(TARGETS["physics_map_scaling"].verdict(r.scaling_efficiency))
    print(f"Dask LocalCluster over the local pool: {r.dask_over_local:.2f}x")
    b = r.mujoco_batch
    print(
        f"the other way, one mujoco.batch.Batch on {b.threads} threads (law vectorised, no "
        f"contact reads: a lower bound): {b.wall_s:.1f} s for {b.steps} steps (the map: "
        f"{r.steps}), {b.over_local:.2f}x the local pool"
    )
    if args.json is not None:
        write_json(args.json, r)
    return 0


def _sizing(scenario: Any, args: argparse.Namespace) -> int:
    """The maps of the next scale sized from costs measured now, printed (and written)."""
    from benchmarks.sizing import SIZING_SAMPLE_GRID, bench_sizing
    from sim.limits import MAX_GRID
    from sim.outputs.files import write_json

    grid, t_final = _map_size(scenario, args, MAX_GRID, 40.0, SIZING_SAMPLE_GRID)
    r = bench_sizing(scenario, grid=grid, t_final=t_final, workers=args.workers)
    print(
        f"{r.scenario} ({r.avoidance}), t = 0..{r.t_final:g} s, measured on {r.workers} "
        f"workers ({r.machine.cpus} CPUs, load {r.machine.load_1min}): physics maps "
        f"{r.sample_grid} x {r.sample_grid} ({r.sample_cells} cells)"
    )
    for law in r.steps_per_cell:
        print(
            f"  {law:9} {r.steps_per_cell[law]:9.0f} steps a cell, "
            f"{r.core_us_per_step[law]:6.2f} us a step of one core"
        )
    print(
        f"  Dask LocalCluster over the local pool: {r.dask_over_local:.2f}x; kinematic "
        f"batch of {r.kinematic_starts} sampled starts on {r.kinematic_threads} threads: "
        f"{r.kinematic_core_ms_per_start:.3f} ms a start of one core"
    )
    print(
        f"sized: the {r.grid} x {r.grid} grid has {r.grid_inside} cells inside D(V); "
        f"sampled maps of {r.sampled_starts} starts"
    )
    for m in r.sizes:
        starts = f"{m.layout} {m.starts}"
        steps = "" if m.steps is None else f"{m.steps:.3g} steps, "
        print(
            f"  {m.map:9} {m.law:9} {starts:16} {steps}{m.core_hours:.3g} core-hours: "
            f"{m.cores_for_one_hour} Dask workers for one hour"
        )
    if args.json is not None:
        write_json(args.json, r)
    return 0


def _map_size(
    scenario: Any,
    args: argparse.Namespace,
    grid: int,
    t_final: float,
    run_grid: int | None = None,
) -> tuple[int, float]:
    """A map's --grid and --t-final, `grid` and `t_final` where not given: at most
    MAX_GRID cells per axis, and runs of at least one physics step and at most
    MAX_T_FINAL; and --workers for the cells of the grid that runs (`run_grid`, or the
    map's own).

    Raises:
        OptionError: Any of these outside that.
    """
    from sim.limits import MAX_GRID, MAX_T_FINAL
    from sim.studies.sweep.options import SweepOptions
    from sim.studies.sweep.plan import map_plan
    from sim.value_checks import require_at_most

    grid = grid if args.grid is None else args.grid
    t_final = t_final if args.t_final is None else args.t_final

    require_at_most("--grid", grid, MAX_GRID, "cells per axis")
    require_at_most("--t-final", t_final, MAX_T_FINAL, "s")
    if t_final < scenario.dt:
        raise OptionError(
            f"--t-final {t_final:g}: shorter than one physics step; allowed: at least "
            f"dt = {scenario.dt:g} s"
        )
    cells = map_plan(scenario, SweepOptions(grid=run_grid or grid)).runs
    check_workers(args.workers, None, cells)
    return grid, t_final


def _print_dynamic(result: DynamicBench) -> None:
    us = result.us_per_step
    print(
        f"dynamic loop, {result.scenario} ({result.avoidance}), {result.steps} steps, "
        f"{result.contact_steps} in contact (fastest of 3, same process)"
    )
    print(f"  bare mj_step, Python loop         {us['bare_mj_step']:8.2f} us/step   1.00x")
    for key, label in (
        ("bare_mj_step_compiled", "bare mj_step, compiled loop"),
        ("closed_loop", "closed loop, compiled (whole run)"),
        ("closed_loop_setup", "  of it, the run's set-up"),
        ("closed_loop_python", "closed loop, law in Python (whole run)"),
        ("control_law", "control law, one state, compiled"),
        ("control_law_call", "control law, one state, a call"),
        ("mj_inverse", "mj_inverse"),
        ("control_law_batch", f"control law, batch of {result.batch_size}"),
    ):
        unit = "state" if "law" in key else "step "
        print(f"  {label:33} {us[key]:8.2f} us/{unit}  {us[key] / us['bare_mj_step']:5.2f}x")
