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


def main(args: argparse.Namespace) -> int:
    """Measure and print; 0 on success."""
    from sim.outputs.files import check_writable, write_json
    from sim.outputs.video import bench_render
    from sim.scenario import load_scenario
    from sim.studies.bench import bench_dynamic, bench_parallel

    if args.json:
        check_writable(args.json)
    result = bench_dynamic(load_scenario(args.scenario))
    us = result["us_per_step"]
    print(
        f"dynamic loop, {result['scenario']}, {result['steps']} steps (fastest of 3, same process)"
    )
    print(f"  bare mj_step               {us['bare_mj_step']:8.2f} us/step   1.00x")
    for key, label in (
        ("closed_loop", "closed loop (whole run)"),
        ("control_law", "control law, one state"),
        ("mj_inverse", "mj_inverse"),
        ("control_law_batch", f"control law, batch of {result['batch_size']}"),
    ):
        unit = "state" if "batch" in key else "step "
        print(f"  {label:26} {us[key]:8.2f} us/{unit}  {us[key] / us['bare_mj_step']:5.2f}x")
    video = bench_render(load_scenario(args.scenario))
    print(
        f"render {video['width']}x{video['height']}, {video['frames']} frames: bare renders "
        f"{video['bare_fps']:.0f} fps, pipeline (trail, text, encode) {video['pipeline_fps']:.0f}"
        f" fps = {video['ratio']:.2f}x; with the physics between frames "
        f"{video['with_physics_fps']:.0f} fps = {video['with_physics_ratio']:.2f}x"
    )
    parallel = bench_parallel(load_scenario(args.scenario))
    rate = parallel["runs_per_second"]
    print(
        f"independent dynamic runs ({parallel['tasks']} of {parallel['t_final']:g} s): "
        f"{rate['1']:.2f} runs/s on 1 worker, {rate['2']:.2f} on 2, "
        f"scaling efficiency {parallel['scaling_efficiency']:.2f}"
    )
    if args.json:
        write_json(args.json, {"dynamic": result, "render": video, "parallel": parallel})
    return 0
