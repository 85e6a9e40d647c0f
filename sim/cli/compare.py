"""`python -m sim compare`: kinematic against dynamic, figures and report."""

from __future__ import annotations

import argparse
from typing import Any

from sim.cli.args import add_law, add_scenario, output_folder, positive_float, scenario_of
from sim.folders import RENDERS
from sim.outputs.files import all_or_nothing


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


@all_or_nothing()
def main(args: argparse.Namespace) -> int:
    """Compare and print the markdown summary; 0 on success."""
    from sim.cli.args import check_outputs
    from sim.studies.model_comparison_files import compare, markdown_summary, output_paths

    scenario = scenario_of(args)
    paths = output_paths(scenario, args.out, args.t_final, not args.no_convergence)
    check_outputs(paths, scenario)  # before the runs
    report = compare(
        scenario, args.out, t_final=args.t_final, with_convergence=not args.no_convergence
    )
    print(markdown_summary(report), end="")
    return 0
