"""`python -m sim compare`: kinematic against dynamic, figures and report."""

from __future__ import annotations

import argparse
from typing import Any

from sim.cli.args import add_law, add_scenario, output_folder, positive_float, scenario_of
from sim.common import RENDERS


def add_parser(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Add the `compare` sub-command."""
    p = subparsers.add_parser(
        "compare", help="kinematic against dynamic: plots, report, convergence"
    )
    add_scenario(p)
    add_law(p)
    p.add_argument(
        "--out", type=output_folder, default=RENDERS, help="output folder (default renders/)"
    )
    p.add_argument("--t-final", type=positive_float, help="end time [s] (default 40)")
    p.add_argument("--no-convergence", action="store_true", help="skip the dt ladder (faster)")


def main(args: argparse.Namespace) -> int:
    """Compare and print the markdown summary; 0 on success."""
    from sim.outputs.files import check_writable
    from sim.studies.compare import compare, markdown_summary, output_paths

    scenario = scenario_of(args)
    for path in output_paths(scenario, args.out):
        check_writable(path)  # before the runs, not after them
    report = compare(
        scenario, args.out, t_final=args.t_final, with_convergence=not args.no_convergence
    )
    print(markdown_summary(report), end="")
    return 0
