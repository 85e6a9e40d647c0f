"""`python -m sim demo`: the main job, `make demo`."""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

from sim.cli.args import output_folder
from sim.folders import RENDERS


def add_parser(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Add the `demo` sub-command."""
    p = subparsers.add_parser(
        "demo", help="the main job: both scenarios, both modes, into renders/"
    )
    p.add_argument(
        "--out", type=output_folder, default=RENDERS, help="output folder (default renders/)"
    )


def main(args: argparse.Namespace) -> int:
    """Run everything into the output folder and print what was made; 0 on success."""
    from sim.outputs.files import check_writable
    from sim.studies.demo import demo, demo_outputs, table

    start = time.perf_counter()
    for path in demo_outputs(args.out):
        check_writable(path)  # before the first run, not after some files are written
    result = demo(args.out)
    for name, c in result.comparisons.items():
        print(
            f"compare {name}: max deviation {c.max_ee_deviation:.3g} m "
            f"({c.max_ee_deviation_after_settle:.3g} m after t = {c.settle_time} s), "
            f"same scheme {c.same_scheme_max_deviation:.3g} m"
        )
    for video, preview in result.videos.values():
        offsets = video.ghost_offset_px
        ghost = (
            "" if offsets is None else f", the ghost at most {max(offsets):.1f} px from the arm"
        )
        print(
            f"video {video.path}: {video.frames} frames, "
            f"contacts shown in {video.contact_frames}{ghost}; preview {preview.path}: "
            f"{preview.frames} frames, {preview.size[0]}x{preview.size[1]} at "
            f"{preview.fps} fps, {preview.bytes} bytes"
        )
    crossing, preview = result.crossing
    print(
        f"video {crossing.path}: {crossing.frames} frames, {crossing.size[0]}x"
        f"{crossing.size[1]}, two laws side by side; preview {preview.path}: "
        f"{preview.frames} frames, {preview.bytes} bytes"
    )
    print(table(result.rows))
    print(f"outputs in {args.out}")
    print(f"demo: {time.perf_counter() - start:.0f} s on {os.cpu_count()} cores")
    return 0
