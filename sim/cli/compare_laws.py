"""`python -m sim compare-laws`: every registered law (and one of yours) on MuJoCo."""

from __future__ import annotations

import argparse
from typing import Any

from sim.cli.args import add_law, add_scenario, output_folder, positive_float, scenario_of
from sim.folders import RENDERS
from sim.outputs.files import all_or_nothing


def add_parser(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Add the `compare-laws` sub-command."""
    p = subparsers.add_parser(
        "compare-laws",
        help="every control law on the same physics: ideal, torque limits, noise",
    )
    add_scenario(p)
    add_law(p)  # a law from a file joins the registered ones; a registered name changes nothing
    p.add_argument("--t-final", type=positive_float, help="end time [s] (the scenario's)")
    p.add_argument(
        "--out", type=output_folder, default=RENDERS, help="output folder (default renders/)"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")


@all_or_nothing()
def main(args: argparse.Namespace) -> int:
    """Run every law under every condition, write JSON, markdown and PNG; 0 on success."""
    from tqdm import tqdm

    from sim.cli.args import check_outputs
    from sim.laws import law_names
    from sim.studies.law_comparison import (
        CONDITIONS,
        compare_laws,
        laws_paths,
        markdown_table,
        write_laws,
    )

    scenario = scenario_of(args)
    check_outputs(laws_paths(scenario, args.out, args.t_final), scenario)  # before the runs
    t_final = scenario.t_final if args.t_final is None else args.t_final
    laws = len({*law_names(), scenario.law_label})
    with tqdm(
        total=laws * len(CONDITIONS), disable=args.quiet or None, unit="run", leave=False
    ) as bar:
        comparison = compare_laws(scenario, t_final, bar.update)
    paths = write_laws(scenario, comparison, args.out)
    print(markdown_table(comparison), end="")
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0
