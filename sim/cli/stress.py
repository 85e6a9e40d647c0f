"""`python -m sim stress`: dynamic runs along the stress axes (ladders from the
scenario's own start), or crossed axes over a sample of starts (`--cross`), in parallel."""

from __future__ import annotations

import argparse
import math
from typing import Any

from sim.cli.args import (
    add_law,
    add_scenario,
    at_least,
    check_outputs,
    check_workers,
    output_folder,
    positive_float,
    scenario_of,
)
from sim.folders import RENDERS
from sim.outcome import REACH_TOLERANCE
from sim.outputs.files import all_or_nothing
from sim.outputs.names import number

T_FINAL = 10.0  # the default of --t-final [s]


def _changed(args: argparse.Namespace) -> list[str]:
    """The name's tokens of the options that change a stress study's content from the
    defaults (`sim.outputs.names`): end time, tolerance, seed."""
    return [
        "" if args.t_final == T_FINAL else number(args.t_final, "s", "t"),
        "" if args.tolerance == REACH_TOLERANCE else number(args.tolerance, label="tol"),
        "" if args.seed == 0 else number(args.seed, label="seed"),
    ]


STARTS = 20  # seeded starts of a grid (--cross) besides the scenario's own


def add_parser(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Add the `stress` sub-command."""
    p = subparsers.add_parser(
        "stress", help="dynamic runs under torque limits, mismatch, noise, rate"
    )
    add_scenario(p)
    add_law(p)
    p.add_argument(
        "--t-final", type=positive_float, default=T_FINAL, help=f"end time [s] ({T_FINAL:g})"
    )
    p.add_argument("--axis", help="one of torque_limit, mass_scale, noise, control_every")
    p.add_argument(
        "--values",
        help="comma-separated values for --axis; a torque limit per joint as T1:T2:...",
    )
    p.add_argument(
        "--cross",
        action="append",
        metavar="AXIS=V1,V2,...",
        help="instead: a grid of crossed axes (once or twice): NAME-VARIANT-LAW-stress-grid*",
    )
    p.add_argument(
        "--starts",
        type=at_least(0),
        help=f"--cross: seeded starts at rest in D(V) besides the scenario's own ({STARTS})",
    )
    p.add_argument(
        "--seed", type=at_least(0), default=0, help="seed of the measurement noise (and starts)"
    )
    p.add_argument(
        "--tolerance",
        type=positive_float,
        default=REACH_TOLERANCE,
        help=f"final distance that counts as reached [m] ({REACH_TOLERANCE:g})",
    )
    p.add_argument("--workers", type=at_least(1), help="local worker processes (default: cores)")
    p.add_argument(
        "--scheduler",
        help="Dask scheduler address, tcp://HOST:PORT, or 'local' to start a LocalCluster here",
    )
    p.add_argument(
        "--out", type=output_folder, default=RENDERS, help="output folder (default renders/)"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")


@all_or_nothing()
def main(args: argparse.Namespace) -> int:
    """Sweep, write the summary and its plot, print a line per axis or point; 0 on success."""
    from tqdm import tqdm

    from sim.errors import OptionError
    from sim.studies.stress_ladder import (
        restrict,
        stress_paths,
        stress_sweep,
        value_text,
        write_stress,
    )

    if args.cross:
        if args.axis is not None or args.values is not None:
            raise OptionError("--cross replaces --axis and --values: give one or the other")
        return _grid(args, STARTS if args.starts is None else args.starts)
    if args.starts is not None:  # the ladders run from the scenario's own start only
        raise OptionError("--starts is for --cross only: the axes run from the scenario's start")
    scenario = scenario_of(args)
    axes = restrict(args.axis, args.values, scenario.geometry.joints)
    only = [] if args.axis is None else [args.axis + (args.values or "")]
    paths = stress_paths(scenario, args.out, *only, *_changed(args))
    check_outputs(paths, scenario)  # before the sweep, not after it
    runs = sum(map(len, axes.values()))
    check_workers(args.workers, args.scheduler, runs)
    with tqdm(total=runs, disable=args.quiet or None, unit="run", leave=False) as bar:
        sweep = stress_sweep(
            scenario,
            axes,
            args.t_final,
            seed=args.seed,
            tolerance=args.tolerance,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=bar.update,
        )
    write_stress(sweep, paths)
    for axis, points in sweep.axes.items():
        cells = ", ".join(f"{value_text(p.value)}: {p.run.outcome}" for p in points)
        print(f"{axis}: {cells}")
    print(f"wrote {paths[0]} and {paths[1]}")
    return 0


def _grid(args: argparse.Namespace, starts: int) -> int:
    """The crossed axes over the starts: counts per point, written and printed."""
    from tqdm import tqdm

    from sim.limits import MAX_RUNS
    from sim.studies.stress_grid import (
        crossed_axes,
        stress_grid,
        stress_grid_paths,
        write_stress_grid,
    )
    from sim.studies.stress_ladder import value_text
    from sim.value_checks import require_at_most

    scenario = scenario_of(args)
    axes = crossed_axes(args.cross, scenario.geometry.joints)
    given = "" if starts == STARTS else number(starts, label="starts")
    crossed = [f"{axis}{','.join(map(value_text, values))}" for axis, values in axes.items()]
    paths = stress_grid_paths(scenario, args.out, *crossed, given, *_changed(args))
    check_outputs(paths, scenario)
    total = (math.prod(map(len, axes.values())) + 1) * (starts + 1)  # + the ideal loop
    require_at_most("points x starts", total, MAX_RUNS, "runs")  # before the bar opens
    check_workers(args.workers, args.scheduler, total)
    with tqdm(total=total, disable=args.quiet or None, unit="run", leave=False) as bar:
        grid = stress_grid(
            scenario,
            axes,
            starts,
            args.t_final,
            args.seed,
            args.tolerance,
            args.workers,
            args.scheduler,
            bar.update,
        )
    write_stress_grid(grid, paths)
    for point in grid.points:
        where = ", ".join(f"{axis} {value_text(v)}" for axis, v in point.values.items())
        counts = ", ".join(f"{o} {n}" for o, n in point.runs.counts.items() if n)
        notes = ", ".join(f"{kind} {n}" for kind, n in point.runs.runs_with_law_notes.items())
        print(f"{where}: {counts}" + (f"; runs with law notes: {notes}" if notes else ""))
    print(f"wrote {paths[0]} and {paths[1]}")
    return 0
