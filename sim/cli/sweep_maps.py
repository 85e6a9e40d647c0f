"""The maps of `python -m sim sweep` other than the kinematic grid: the physics map
(`--mode dynamic`) and the sampled map (`--sample N`), and the rule for every sweep
output's name."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sim.cli.args import check_outputs, check_workers, progress_bar
from sim.errors import OptionError
from sim.folders import RENDERS
from sim.limits import MAX_RUNS
from sim.outputs.names import end_time, number, output_stem
from sim.scenario import Scenario
from sim.studies.sweep.domain import Draw, axis_name
from sim.studies.sweep.options import SweepOptions
from sim.studies.sweep.plan import map_plan
from sim.studies.sweep.roa import roa_map
from sim.studies.sweep.sampled import Share
from sim.value_checks import require_at_most


def sweep_stem(scenario: Scenario, options: SweepOptions, kind: str) -> str:
    """NAME-VARIANT-LAW-KIND and the options that change a sweep's content from the
    defaults (`sim.outputs.names`): the map's plane (`theta2+theta3`) and grid, end
    time, tolerance and the kinematic runs' rtol (a physics map holds its kinematic map's
    verdicts too), and for the parameter sweeps what they sweep."""
    d = SweepOptions()
    a_map = kind != "params"
    tokens = [
        "+".join(map(axis_name, options.axes)) if a_map and options.axes != d.axes else "",
        number(options.grid, label="grid") if a_map and options.grid != d.grid else "",
        end_time(scenario, options.t_final),
        "" if options.tolerance == d.tolerance else number(options.tolerance, label="tol"),
        "" if options.rtol == d.rtol else number(options.rtol, label="rtol"),
    ]
    if kind == "params":
        tokens += [
            "+".join(options.params),
            "" if options.values == d.values else number(options.values, label="values"),
            "" if options.decades == d.decades else number(options.decades, label="decades"),
            "" if options.samples == d.samples else number(options.samples, label="samples"),
            "" if options.seed == d.seed else number(options.seed, label="seed"),
        ]
    return output_stem(scenario, kind, *tokens)


def physics_map_command(scenario: Scenario, options: SweepOptions, stem: Path, args: Any) -> int:
    """The physics map: the kinematic map and the MuJoCo runs of the same cells."""
    from sim.outputs.figure import save_figure
    from sim.outputs.files import write_json
    from sim.studies.sweep.physics import physics_map, physics_summary
    from sim.studies.sweep.physics_figure import physics_figure

    if args.only == "params":
        raise OptionError("--mode dynamic makes the map only: no --only params")
    png, js = Path(f"{stem}.png"), Path(f"{stem}.json")  # a token may hold a dot
    check_outputs([png, js], scenario)
    plan = map_plan(scenario, options)
    check_workers(args.workers, args.scheduler, plan.runs)
    with progress_bar(plan.runs + 1, f"{scenario.name} kinematic map") as bar:
        kinematic = roa_map(plan, bar)
    with progress_bar(plan.runs, f"{scenario.name} MuJoCo runs") as bar:
        physics = physics_map(plan, args.workers, bar, args.scheduler)
    write_json(js, physics_summary(physics, kinematic))
    save_figure(physics_figure(kinematic, physics), png)
    counts = ", ".join(f"{k} {v}" for k, v in physics.counts().items() if v)
    print(f"{scenario.name} ({scenario.variant}) on MuJoCo: {plan.runs} starts: {counts}")
    print(f"{png}, {js.name}: physics map")
    return 0


def sampled_map_command(scenario: Scenario, given: tuple[str, ...], args: Any) -> int:
    """The sampled map (`sim.studies.sweep.sampled`), kinematic or on MuJoCo too; `given`
    names the flags of the parameter sweeps given, of which only --seed applies."""
    from sim.outputs.files import write_json
    from sim.studies.sweep.sampled import sampled_map, sampled_summary

    refused = [f"--{name}" for name in given if name != "seed"]
    refused += [
        flag
        for flag, value in (("--grid", args.grid), ("--only", args.only), ("--axes", args.axes))
        if value
    ]
    if refused:
        raise OptionError(
            f"--sample {args.sample} makes the sampled map alone; "
            f"{', '.join(refused)} cannot be given with it"
        )
    require_at_most("--sample", args.sample, MAX_RUNS, "runs")
    options = SweepOptions(
        t_final=args.t_final,
        tolerance=args.tolerance,
        rtol=args.rtol,
        seed=SweepOptions.seed if args.seed is None else args.seed,
    )
    physics = args.mode == "dynamic"
    what = "physics-sample" if physics else "sample"
    stem = sweep_stem(scenario, options, what) + "-" + number(args.sample, label="n")
    if options.seed != SweepOptions.seed:
        stem += "-" + number(options.seed, label="seed")
    js = (args.out if args.out is not None else RENDERS) / f"{stem}.json"
    check_outputs([js], scenario)
    check_workers(args.workers, args.scheduler, args.sample)
    runs = args.sample * (2 if physics else 1)
    with progress_bar(runs, f"{scenario.name} sampled map") as bar:
        workers = args.workers or (1 if args.scheduler is None and not physics else None)
        m = sampled_map(scenario, args.sample, options, physics, workers, args.scheduler, bar)
    write_json(js, sampled_summary(m))
    print(sample_line(scenario, m.draw, "kinematic", m.kinematic_shares()))
    if (found := m.physics_shares()) is not None:
        print(sample_line(scenario, m.draw, "on MuJoCo", found))
    print(f"{js}: sampled map")
    return 0


def sample_line(scenario: Scenario, draw: Draw, where: str, found: dict[str, Share]) -> str:
    """Acceptance and each outcome that happened, its count, share and 95 % interval."""
    parts = ", ".join(
        f"{o} {s.count} ({percent(s.share)} [{percent(s.wilson95[0])}, {percent(s.wilson95[1])}])"
        for o, s in found.items()
        if s.count
    )
    return (
        f"{scenario.name} ({scenario.variant}) {where}: {len(draw.q)} starts of {draw.drawn} "
        f"drawn (acceptance {draw.acceptance:.1%}): {parts}"
    )


def percent(share: float) -> str:
    """The share in percent to one decimal, or to as many more as keep one strictly
    between 0 and 1 off 0 % and 100 %: 2 runs in 10^5 are not [0.0%, 0.0%], which would
    claim a certainty that no sample gives."""
    decimals = 1
    while 0 < share < 1 and f"{share:.{decimals}%}" in (f"{0:.{decimals}%}", f"{1:.{decimals}%}"):
        decimals += 1
    return f"{share:.{decimals}%}"
