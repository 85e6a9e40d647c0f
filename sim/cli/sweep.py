"""`python -m sim sweep`: the region-of-attraction map and the parameter sweeps
(`sim.studies.sweep`), with progress bars on stderr and a line of findings each."""

from __future__ import annotations

import argparse
import re
from pathlib import Path
from typing import Any

from sim.choices import MODES
from sim.cli.args import (
    add_law,
    add_scenario,
    at_least,
    check_outputs,
    check_workers,
    positive_float,
    progress_bar,
    scenario_of,
)
from sim.cli.sweep_maps import physics_map_command, sampled_map_command, sweep_stem
from sim.errors import OptionError
from sim.folders import RENDERS
from sim.limits import MAX_RUNS
from sim.outputs.files import all_or_nothing
from sim.scenario import Scenario
from sim.studies.sweep.claims import Claim, claims, params_summary
from sim.studies.sweep.domain import DEFAULT_AXES, check_axes
from sim.studies.sweep.figures import params_figure, roa_figure
from sim.studies.sweep.options import SweepOptions
from sim.studies.sweep.params import check_parameters, parameter_sweeps, sweep_starts
from sim.studies.sweep.plan import map_plan
from sim.studies.sweep.roa import RoaMap, roa_map, roa_summary
from sim.value_checks import require_at_most

KINDS = ("roa", "params")
# Flags of the parameter sweeps alone, None when not given: refused where none runs.
PARAMS_ONLY = ("param", "values", "decades", "samples", "seed")


def add_parser(subparsers: Any) -> None:
    """Add the `sweep` sub-command to the CLI's sub-parsers."""
    p = subparsers.add_parser(
        "sweep",
        help="region-of-attraction map and parameter sweeps (PNG + JSON)",
        description="Batched kinematic runs: a region-of-attraction map over a plane of "
        "two joints (--axes, default theta1,theta2; the others at the scenario's start) and "
        "sweeps of each alpha and beta. Writes SWEEP-roa.png/.json and "
        "SWEEP-params.png/.json in --out.",
    )
    add_scenario(p)
    add_law(p)
    p.add_argument("--only", choices=KINDS, help="only the map (roa) or only the sweeps (params)")
    p.add_argument(
        "--mode",
        choices=MODES,
        default="kinematic",
        help="dynamic: the map's cells as MuJoCo runs, beside the kinematic map (a physics map)",
    )
    p.add_argument(
        "--workers",
        type=at_least(1),
        help="map: local worker processes (dynamic default: cores; kinematic: 1, whose law "
        "uses every core)",
    )
    p.add_argument(
        "--scheduler",
        help="map: a Dask scheduler to run on, tcp://HOST:PORT, or 'local' to start a "
        "LocalCluster here (of --workers processes)",
    )
    p.add_argument(
        "--grid",
        type=at_least(1),
        help=f"cells per axis of the map (default {SweepOptions.grid})",
    )
    p.add_argument(
        "--axes",
        type=joint_pair,
        metavar="theta_i,theta_j",
        help="the map's plane: the two joints it varies, rows then columns, every other "
        "joint at the scenario's start (default theta1,theta2)",
    )
    p.add_argument(
        "--sample",
        type=at_least(1),
        metavar="N",
        help="instead of the grid map: N starts at rest drawn uniformly over the joint box "
        "(seeded by --seed), those inside D(V) run, each outcome's share with its 95 %% "
        "Wilson interval (JSON)",
    )
    p.add_argument(
        "--t-final", type=positive_float, help="end of each run [s] (default: the scenario's)"
    )
    p.add_argument(
        "--tolerance",
        type=positive_float,
        default=SweepOptions.tolerance,
        help=f"distance that counts as reached [m] (default {SweepOptions.tolerance:g})",
    )
    p.add_argument(
        "--rtol",
        type=positive_float,
        default=SweepOptions.rtol,
        help=f"relative tolerance of the integrator (default {SweepOptions.rtol:g})",
    )
    p.add_argument(
        "--param",
        action="append",
        metavar="NAME",
        help="parameter to sweep (alpha1 .. alphan or an avoidance function name for "
        "its beta); repeat for more; default all",
    )
    p.add_argument(
        "--values",
        type=at_least(1),
        help=f"values per parameter (default {SweepOptions.values})",
    )
    p.add_argument(
        "--decades",
        type=positive_float,
        help=f"sweep nominal x 10^[-D, D] (default {SweepOptions.decades:g})",
    )
    p.add_argument(
        "--samples",
        type=at_least(0),
        help=f"random initial states per parameter value (default {SweepOptions.samples})",
    )
    p.add_argument(
        "--seed",
        type=at_least(0),
        help=f"seed of the sweeps' random initial states (default {SweepOptions.seed})",
    )
    p.add_argument("--out", type=Path, help="output folder (default renders/)")


@all_or_nothing()
def main(args: argparse.Namespace) -> int:
    """Run `python -m sim sweep`; returns the exit code."""
    from sim.outputs.figure import save_figure
    from sim.outputs.files import write_json

    scenario = scenario_of(args)
    given = tuple(name for name in PARAMS_ONLY if getattr(args, name) is not None)
    if args.sample is not None:
        return sampled_map_command(scenario, given, args)
    _check_params_only(args, scenario, given)
    if args.axes is not None:
        if args.only == "params":
            raise OptionError("--axes: for the map, which --only params leaves out")
        check_axes(scenario, args.axes)
    options = SweepOptions(
        grid=SweepOptions.grid if args.grid is None else args.grid,
        axes=DEFAULT_AXES if args.axes is None else args.axes,
        t_final=args.t_final,
        tolerance=args.tolerance,
        rtol=args.rtol,
        values=SweepOptions.values if args.values is None else args.values,
        decades=SweepOptions.decades if args.decades is None else args.decades,
        samples=SweepOptions.samples if args.samples is None else args.samples,
        seed=SweepOptions.seed if args.seed is None else args.seed,
        params=tuple(args.param or ()),
    )
    params = check_parameters(scenario, options.params)
    folder = args.out if args.out is not None else RENDERS
    if not scenario.batched:  # its maps integrate each start; the sweeps vary alpha and beta
        if args.only == "params":
            raise OptionError(
                f"--law {scenario.law_label} maps only: the parameter sweeps vary the "
                "paper's alpha and beta"
            )
        args.only = "roa"
    if args.mode == "dynamic":
        return physics_map_command(
            scenario, options, folder / sweep_stem(scenario, options, "physics"), args
        )
    kinds = (args.only,) if args.only else KINDS
    stems = {k: folder / sweep_stem(scenario, options, k) for k in kinds}
    outputs = {k: (Path(f"{stem}.png"), Path(f"{stem}.json")) for k, stem in stems.items()}
    check_outputs([path for pair in outputs.values() for path in pair], scenario)
    # Every run of the command counted before the first: the map's and the sweeps'.
    plan = map_plan(scenario, options) if "roa" in outputs else None
    inside = 0 if plan is None else plan.runs
    total = len(params) * options.values * (options.samples + 1) if "params" in outputs else 0
    require_at_most("parameters x values x starts", total, MAX_RUNS, "runs")
    check_workers(args.workers, args.scheduler, inside + total)
    if plan is not None:
        with progress_bar(inside + 1, f"{scenario.name} map") as bar:
            workers = args.workers or (1 if args.scheduler is None else None)
            m = roa_map(plan, bar, workers, args.scheduler)
        png, js = outputs["roa"]
        write_json(js, roa_summary(m))
        save_figure(roa_figure(m), png)
        print(_roa_line(m))
        print(f"{png}, {js.name}: region-of-attraction map")
    if "params" in outputs:
        starts = sweep_starts(scenario, options)
        with progress_bar(total, f"{scenario.name} sweeps") as bar:
            workers = args.workers or (1 if args.scheduler is None else None)
            sweeps = parameter_sweeps(
                scenario, params, starts, options, bar, workers, args.scheduler
            )
        png, js = outputs["params"]
        write_json(js, params_summary(scenario, sweeps, starts, options))
        save_figure(params_figure(scenario, sweeps), png)
        print(_params_line(scenario, claims(sweeps)))
        print(f"{png}, {js.name}: parameter sweeps")
    return 0


def joint_pair(text: str) -> tuple[int, int]:
    """--axes: 'theta_i,theta_j', two joints numbered from 1, as 0-based indices."""
    match = re.fullmatch(r"theta([1-9][0-9]*),theta([1-9][0-9]*)", text.strip())
    if match is None:
        raise argparse.ArgumentTypeError(
            f"expected two joints theta_i,theta_j (as theta2,theta3), got '{text}'"
        )
    return int(match[1]) - 1, int(match[2]) - 1


def _check_params_only(args: Any, scenario: Scenario, given: tuple[str, ...]) -> None:
    """A flag of the parameter sweeps given (`given`, by name) to a command that runs
    none is refused, not dropped in silence."""
    if not given:
        return
    flags = ", ".join(f"--{name}" for name in given)
    if args.mode == "dynamic":
        raise OptionError(f"{flags}: for the parameter sweeps; --mode dynamic makes the map only")
    if scenario.law != "lyapunov":
        raise OptionError(
            f"{flags}: for the parameter sweeps; --law {scenario.law_label} maps only"
        )
    if args.only == "roa":
        raise OptionError(f"{flags}: for the parameter sweeps, which --only roa leaves out")


def _roa_line(m: RoaMap) -> str:
    """The map's counts per outcome and its three largest traps."""
    counts = ", ".join(f"{k} {v}" for k, v in m.result.counts().items() if v)
    traps = "; ".join(
        f"{t.count} at theta {t.theta_deg} deg, ee {t.ee}, {t.distance:.3g} m "
        f"from the target; smallest W there {t.smallest_W_there}"
        for t in m.traps()[:3]
    )
    failed = "".join(
        f"\n  chunk of starts {c.starts[0]}..{c.starts[1]} failed: {c.error}" for c in m.errors
    )
    return (
        f"{m.plan.scenario.name} ({m.plan.scenario.variant}): {m.plan.runs} states: {counts}"
        + (f"\n  traps: {traps}" if traps else "\n  no traps")
        + failed
    )


def _params_line(scenario: Scenario, found: list[Claim]) -> str:
    """Each claim and the parameters by the trend of their pooled measure."""
    head = f"{scenario.name} ({scenario.variant}) parameter sweeps"
    lines = [f"{head} (trend of the pooled measure):"]
    for c in found:
        trends = ", ".join(f"{k}: {', '.join(v)}" for k, v in c.pooled.items())
        lines.append(f"  {c.text}\n    {trends}")
    return "\n".join(lines)
