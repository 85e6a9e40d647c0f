"""`python -m sim bench`: the benchmarks, each a ratio measured side by side."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def add_parser(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Add the `bench` sub-command."""
    p = subparsers.add_parser(
        "bench", help="cost per step of the closed loop against bare mj_step"
    )
    p.add_argument("scenario", nargs="?", default="scenario2", help="default scenario2")
    p.add_argument("--json", type=Path, help="write the figures here too")
    p.add_argument(
        "--laws",
        action="store_true",
        help="instead: the CBF law's cost per step against the paper's law (clearance variant)",
    )


def main(args: argparse.Namespace) -> int:
    """Measure and print; 0 on success."""
    from sim.common import VARIANTS
    from sim.outputs.files import check_writable, write_json
    from sim.outputs.video import bench_render
    from sim.scenario import load_scenario
    from sim.studies.bench import bench_dynamic, bench_parallel, bench_startup

    if args.json:
        check_writable(args.json)
    scenario = load_scenario(args.scenario)
    if args.laws:
        return _laws(scenario.with_variant("clearance"), args.json)
    # First, as `stress` runs them: from a process whose numba threads have not started,
    # whose worker processes fork (`sim.studies.parallel`).
    parallel = bench_parallel(scenario)
    dynamic = {v: bench_dynamic(scenario.with_variant(v)) for v in VARIANTS}
    for result in dynamic.values():
        _print_dynamic(result)
    startup = bench_startup(args.scenario)
    print(
        f"{startup['command']}: {startup['warm_s']:.2f} s wall with numba's cache warm, "
        f"{startup['cold_s']:.2f} s cold (every compiled function compiled)"
    )
    clearance, paper = dynamic["clearance"], dynamic["paper"]
    for line in (
        _target("closed loop, clearance", clearance["closed_loop_over_bare"], 1.5, "x bare"),
        _target("closed loop, paper", paper["closed_loop_over_bare"], 1.5, "x bare"),
        _target("control law, one state", clearance["us_per_step"]["control_law"], 1.0, " us"),
        _target("control law, batch", clearance["us_per_step"]["control_law_batch"], 0.2, " us"),
        _target("run --mode dynamic, warm", startup["warm_s"], 1.5, " s"),
    ):
        print(line)
    video = bench_render(scenario)
    print(
        f"render {video['width']}x{video['height']}, {video['frames']} frames: bare renders "
        f"{video['bare_fps']:.0f} fps, pipeline (trail, text, encode) {video['pipeline_fps']:.0f}"
        f" fps = {video['ratio']:.2f}x; with the physics between frames "
        f"{video['with_physics_fps']:.0f} fps = {video['with_physics_ratio']:.2f}x"
    )
    rate = parallel["runs_per_second"]
    print(
        f"independent dynamic runs ({parallel['tasks']} of {parallel['t_final']:g} s): "
        f"{rate['1']:.2f} runs/s on 1 worker, {rate['2']:.2f} on 2, "
        f"scaling efficiency {parallel['scaling_efficiency']:.2f}"
    )
    if args.json:
        document = {"dynamic": dynamic, "startup": startup, "render": video, "parallel": parallel}
        write_json(args.json, document)
    return 0


def _laws(scenario: Any, json_path: Path | None) -> int:
    """The CBF law's cost per step against the paper's law, printed (and written)."""
    from sim.errors import OptionError
    from sim.outputs.files import write_json
    from sim.studies.bench import bench_laws
    from sim.studies.qp_solvers import missing_solvers

    if missing := missing_solvers():
        raise OptionError(
            f"bench --laws compares QP solvers and needs {', '.join(missing)}; allowed: "
            "with the development dependencies installed (pip install -e '.[dev]')"
        )
    r = bench_laws(scenario)
    us = r["us_per_step"]
    print(
        f"control laws on the physics loop, {r['scenario']} ({r['avoidance']}), {r['steps']} "
        "steps (fastest of 3, same process)"
    )
    for key, label in (
        ("lyapunov_compiled", "paper's law, compiled loop"),
        ("lyapunov_python", "paper's law, loop through the bindings"),
        ("cbf", "CBF law (Python loop, QP per step)"),
        ("cbf_500_N_m", "CBF law, 500 N m: torque rows, M and b"),
        ("cbf_command", "CBF command alone, one state"),
    ):
        ratio = us[key] / us["lyapunov_compiled"]
        print(f"  {label:40} {us[key]:8.2f} us/step  {ratio:6.2f}x")
    print(
        f"CBF law over the paper's: {r['cbf_over_lyapunov_compiled']:.1f}x its compiled loop, "
        f"{r['cbf_over_lyapunov_python']:.2f}x the same loop through the bindings"
    )
    qp = r["qp_solvers"]
    print(
        f"the filter's QPs at {qp['torque_limit']:g} N m where u_nom breaks a row: {qp['qps']} "
        f"of 2 variables and {qp['rows']} rows, each solver called directly"
    )
    for name, us_qp in qp["us_per_qp"].items():
        ratio = us_qp / qp["us_per_qp"]["daqp"]
        distance = qp["max_distance_to_daqp"][name]
        print(f"  {name:12} {us_qp:7.2f} us/QP {ratio:6.2f}x, largest |u - u_daqp| {distance:.1e}")
    if json_path is not None:
        write_json(json_path, r)
    return 0


def _target(name: str, value: float, limit: float, unit: str) -> str:
    """'target NAME: at most LIMIT: met (VALUE)' or 'MISSED by X %'."""
    verdict = "met" if value <= limit else f"MISSED by {100 * (value / limit - 1):.0f} %"
    return f"target {name}: at most {limit:g}{unit}: {verdict} ({value:.3g}{unit})"


def _print_dynamic(result: dict[str, Any]) -> None:
    us = result["us_per_step"]
    print(
        f"dynamic loop, {result['scenario']} ({result['avoidance']}), {result['steps']} steps, "
        f"{result['contact_steps']} in contact (fastest of 3, same process)"
    )
    print(f"  bare mj_step, Python loop         {us['bare_mj_step']:8.2f} us/step   1.00x")
    for key, label in (
        ("bare_mj_step_compiled", "bare mj_step, compiled loop"),
        ("closed_loop", "closed loop, compiled (whole run)"),
        ("closed_loop_python", "closed loop, bindings (whole run)"),
        ("control_law", "control law, one state, compiled"),
        ("control_law_call", "control law, one state, a call"),
        ("mj_inverse", "mj_inverse"),
        ("control_law_batch", f"control law, batch of {result['batch_size']}"),
    ):
        unit = "state" if "law" in key else "step "
        print(f"  {label:33} {us[key]:8.2f} us/{unit}  {us[key] / us['bare_mj_step']:5.2f}x")
