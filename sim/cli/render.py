"""`python -m sim render SCENARIO`: an MP4 video of a dynamic run (`sim.outputs.video`)."""

from __future__ import annotations

import argparse
import re
from pathlib import Path
from typing import Any

from sim.cli.args import add_law, add_scenario, check_outputs, scenario_of
from sim.common import RENDERS
from sim.outputs.video import RenderOptions, render_scenario


def _size(text: str) -> tuple[int, int]:
    """WIDTHxHEIGHT [px] as (width, height); their limits are `RenderOptions`'s to check."""
    match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if match is None:
        raise argparse.ArgumentTypeError(
            f"expected WIDTHxHEIGHT in pixels, e.g. 640x480, got '{text}'"
        )
    return int(match[1]), int(match[2])


def add_parser(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Add the `render` sub-command."""
    p = subparsers.add_parser("render", help="an MP4 video of a dynamic run (headless)")
    add_scenario(p)
    add_law(p)
    p.add_argument("--out", type=Path, help="MP4 path (default renders/SCENARIO.mp4)")
    p.add_argument("--fps", type=float, default=30.0, help="video frame rate [1/s] (default 30)")
    p.add_argument(
        "--size",
        type=_size,
        default=(640, 480),
        metavar="WxH",
        help="frame size [px], both even (default 640x480)",
    )
    p.add_argument(
        "--speed", type=float, default=1.0, help="simulated seconds per video second (default 1)"
    )
    p.add_argument("--t-final", type=float, help="end time [s] (default: the scenario's)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def main(args: argparse.Namespace) -> int:
    """`python -m sim render`: 0 when the run reached t_final, 1 when it stopped early."""
    options = RenderOptions(
        fps=args.fps,
        width=args.size[0],
        height=args.size[1],
        speed=args.speed,
        t_final=args.t_final,
        quiet=args.quiet,
    )
    scenario = scenario_of(args)
    out = args.out
    if out is None:
        RENDERS.mkdir(exist_ok=True)
        law = "" if scenario.law == "lyapunov" else f"-{scenario.law}"
        out = RENDERS / f"{scenario.name}{law}.mp4"
    check_outputs({"--out": out}, scenario)
    summary = render_scenario(scenario, out, options)
    width, height = summary["size"]
    print(
        f"{out}: {summary['frames']} frames {width}x{height} at {summary['fps']:g} fps, "
        f"t = 0..{summary['t_simulated']:g} s simulated, contacts {summary['contact_count']} "
        f"(shown in {summary['contact_frames']} frames)"
    )
    if summary["stop"]:
        print(f"  STOPPED: {summary['stop']}")
    return 0 if summary["stop"] is None else 1
