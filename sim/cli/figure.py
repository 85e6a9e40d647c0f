"""`python -m sim figure`: the paper-style figure of a run."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from sim.choices import MODES
from sim.cli.args import add_law, add_scenario, check_outputs, positive_float, scenario_of
from sim.errors import OptionError
from sim.folders import RENDERS
from sim.outputs.names import end_time, output_stem


def add_parser(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Add the `figure` sub-command."""
    p = subparsers.add_parser("figure", help="the paper-style figure of a run (PNG)")
    add_scenario(p)
    add_law(p)
    p.add_argument("--mode", choices=MODES, default="kinematic")
    p.add_argument("--t-final", type=positive_float, help="end time [s] (default 40)")
    p.add_argument("--fk-start", action="store_true", help="kinematic: start at FK(theta)")
    p.add_argument(
        "--out", type=Path, help="PNG path (default renders/NAME-VARIANT-LAW-figure[-OPTIONS].png)"
    )


def main(args: argparse.Namespace) -> int:
    """Run and draw; 0 when the run reached its end, else 1 (the figure is written)."""
    from sim.outputs.figure import arm_figure, save_figure
    from sim.runner import run

    if args.mode == "dynamic" and args.fk_start:
        raise OptionError("--fk-start: for --mode kinematic only (dynamic runs start at FK)")
    scenario = scenario_of(args)
    # The name's options (`sim.outputs.names`): the mode, the end time, an FK start.
    tokens = (
        "" if args.mode == "kinematic" else args.mode,
        end_time(scenario, args.t_final),
        "fkstart" if args.fk_start else "",
    )
    out = args.out or RENDERS / f"{output_stem(scenario, 'figure', *tokens)}.png"
    check_outputs({"--out": out}, scenario)
    result = run(scenario, args.mode, t_final=args.t_final, fk_start=args.fk_start)
    save_figure(arm_figure(scenario, result.trajectory, result.mode), out)
    print(f"{out}: {scenario.name} {args.mode} figure")
    return 0 if result.ok else 1
