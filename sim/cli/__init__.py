"""The command line, a thin layer over `sim.runner` and friends.

Bad input gets one line on stderr naming what is wrong and what is allowed, exit code 2,
and nothing written; a run that stops early (a barrier crossed, a solver failure) exits 1
after writing its report. `--debug` shows the traceback of an unexpected error.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from controller import ParameterError
from sim.cli.args import add_scenario, at_least, number_pair, positive_float, scenario_of
from sim.common import RENDERS
from sim.errors import RunFailed, SimError
from sim.outputs.render import add_parser as add_render_parser
from sim.outputs.render import cmd_render
from sim.studies.sweep import add_parser as add_sweep_parser
from sim.studies.sweep import cmd_sweep


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is a `SimError` (one line, exit code 2)."""

    def error(self, message: str) -> NoReturn:
        raise SimError(f"{self.prog}: {message}")


def _add_stress(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("physics under stress (dynamic mode)")
    g.add_argument(
        "--torque-limit", type=number_pair(), metavar="T[,T2]", help="motor saturation [N m]"
    )
    g.add_argument(
        "--mass-scale",
        type=positive_float,
        default=1.0,
        help="mass factor of the controller's model of the arm (model mismatch)",
    )
    g.add_argument(
        "--noise",
        type=number_pair(allow_zero=True),
        default=(0.0, 0.0),
        metavar="SQ[,SW]",
        help="measurement noise std on q [rad] and omega [rad/s]",
    )
    g.add_argument("--seed", type=at_least(0), default=0, help="seed of the noise")
    g.add_argument(
        "--control-every",
        type=at_least(1),
        default=1,
        metavar="K",
        help="update the controller every K physics steps, holding its torques",
    )


def _stress(args: argparse.Namespace) -> Any:
    from sim.physics.loop import Stress

    stress = Stress(
        torque_limit=args.torque_limit,
        mass_scale=args.mass_scale,
        noise=args.noise,
        seed=args.seed,
        control_every=args.control_every,
    )
    return None if stress == Stress() else stress


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m sim", description=__doc__.splitlines()[0])
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("run", help="run a scenario and report on it")
    add_scenario(p, optional=True)
    p.add_argument(
        "--from-report", type=Path, help="run again what this JSON run report describes"
    )
    p.add_argument("--mode", choices=("kinematic", "dynamic"), default="kinematic")
    p.add_argument("--t-final", type=positive_float, help="end time [s] (default 40)")
    p.add_argument("--dt", type=positive_float, help="physics timestep [s] (dynamic)")
    p.add_argument(
        "--integrator",
        choices=("euler", "implicitfast", "rk4"),
        default="euler",
        help="MuJoCo integrator (dynamic)",
    )
    p.add_argument(
        "--fk-start",
        action="store_true",
        help="kinematic: start x1, x2 at FK(theta) rather than the scenario's printed values",
    )
    p.add_argument("--json", type=Path, help="write the run report here")
    p.add_argument("--trajectory", type=Path, help="write the trajectory CSV here")
    _add_stress(p)

    p = sub.add_parser("figure", help="the paper-style figure of a run (PNG)")
    add_scenario(p)
    p.add_argument("--mode", choices=("kinematic", "dynamic"), default="kinematic")
    p.add_argument("--t-final", type=positive_float, help="end time [s] (default 40)")
    p.add_argument("--fk-start", action="store_true", help="kinematic: start at FK(theta)")
    p.add_argument("--out", type=Path, help="PNG path (default renders/SCENARIO-figure.png)")

    p = sub.add_parser("compare", help="kinematic against dynamic: plots, report, convergence")
    add_scenario(p)
    p.add_argument("--out", type=Path, default=RENDERS, help="output folder (default renders/)")
    p.add_argument("--t-final", type=positive_float, help="end time [s] (default 40)")
    p.add_argument("--no-convergence", action="store_true", help="skip the dt ladder (faster)")

    p = sub.add_parser("stress", help="dynamic runs under torque limits, mismatch, noise, rate")
    add_scenario(p)
    p.add_argument("--t-final", type=positive_float, default=10.0, help="end time [s] (10)")
    p.add_argument("--axis", help="one of torque_limit, mass_scale, noise, control_every")
    p.add_argument("--values", help="comma-separated values for --axis")
    p.add_argument("--seed", type=at_least(0), default=0, help="seed of the measurement noise")
    p.add_argument(
        "--tolerance",
        type=positive_float,
        default=0.01,
        help="final distance that counts as reached [m] (0.01)",
    )
    p.add_argument("--workers", type=at_least(1), help="local worker processes (default: cores)")
    p.add_argument("--scheduler", help="Dask scheduler address, tcp://HOST:PORT")
    p.add_argument("--out", type=Path, default=RENDERS, help="output folder (default renders/)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")

    p = sub.add_parser("demo", help="the main job: both scenarios, both modes, into renders/")
    p.add_argument("--out", type=Path, default=RENDERS, help="output folder (default renders/)")

    p = sub.add_parser("bench", help="cost per step of the closed loop against bare mj_step")
    p.add_argument("scenario", nargs="?", default="scenario2", help="default scenario2")
    p.add_argument("--json", type=Path, help="write the figures here too")
    add_render_parser(sub)
    add_sweep_parser(sub)
    return parser


def _summary(report: dict[str, Any]) -> str:
    reach = report["time_to_reach"]
    fmt = {k: "not reached" if v is None else f"{v:g} s" for k, v in reach.items()}
    lines = [
        f"{report['scenario']} ({report['mode']}, {report['avoidance']} avoidance), "
        f"t = 0..{report['t_end']:g} s",
        f"  final distance to target {report['final']['distance']:.3g} m; reached within "
        + ", ".join(f"{k} m: {v}" for k, v in fmt.items()),
    ]
    if report["distance_at"]:
        at = ", ".join(f"t = {k} s: {v:.3g} m" for k, v in report["distance_at"].items())
        lines.append(f"  distance at {at}")
    V = report["V"]
    lines.append(
        f"  V {V['initial']:.4g} -> {V['final']:.3g}, "
        + ("nonincreasing" if V["monotone"] else f"ROSE by up to {V['largest_increase']:.3g}")
    )
    name, value = min(report["min_W"].items(), key=lambda kv: kv[1])
    lines.append(f"  smallest avoidance function: {name} = {value:.4g}")
    if "contact_count" in report:
        pair, clearance = min(report["min_clearance"].items(), key=lambda kv: kv[1])
        tau = report["max_abs_torque"]
        peak = "none applied" if tau is None else f"{tau[0]:.4g}, {tau[1]:.4g} N m"
        lines.append(
            f"  contacts {report['contact_count']}; smallest clearance {pair} {clearance:.4g} m; "
            f"peak torques {peak}"
        )
    if report["stop"]:
        lines.append(f"  STOPPED: {report['stop']}")
    return "\n".join(lines)


def _read_report(path: Path) -> dict[str, Any]:
    import json

    try:
        report = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SimError(f"report {path} not found") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise SimError(f"report {path} is not readable JSON: {err}") from None
    if not isinstance(report, dict):
        raise SimError(f"report {path} is not a run report (a JSON object)")
    return report


def _cmd_run(args: argparse.Namespace) -> int:
    from sim.outputs.report import check_writable, trajectory_csv, write_json, write_text
    from sim.runner import rerun, run

    for path in (args.json, args.trajectory):
        if path is not None:
            check_writable(path)
    if (args.scenario is None) == (args.from_report is None):
        raise SimError("run: give either SCENARIO or --from-report PATH, not both or neither")
    if args.from_report is not None:
        result = rerun(_read_report(args.from_report))
    else:
        result = run(
            scenario_of(args),
            args.mode,
            t_final=args.t_final,
            dt=args.dt,
            integrator=args.integrator,
            fk_start=args.fk_start,
            stress=_stress(args),
        )
    print(_summary(result.report))
    if args.json:
        write_json(args.json, result.report)
    if args.trajectory:
        write_text(args.trajectory, trajectory_csv(result.trajectory))
    return 0 if result.ok else 1


def _cmd_figure(args: argparse.Namespace) -> int:
    from sim.outputs.figure import arm_figure, save_figure
    from sim.outputs.report import check_writable
    from sim.runner import run

    scenario = scenario_of(args)
    out = args.out or RENDERS / f"{scenario.name}-figure.png"
    check_writable(out)
    result = run(scenario, args.mode, t_final=args.t_final, fk_start=args.fk_start)
    save_figure(arm_figure(result), out)
    print(f"{out}: {scenario.name} {args.mode} figure")
    return 0 if result.ok else 1


def _cmd_compare(args: argparse.Namespace) -> int:
    from sim.studies.compare import compare, markdown_summary

    if not args.out.is_dir():
        raise SimError(f"output folder {args.out} does not exist")
    report = compare(
        scenario_of(args), args.out, t_final=args.t_final, with_convergence=not args.no_convergence
    )
    print(markdown_summary(report), end="")
    return 0


def _cmd_stress(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from sim.studies.stress import restrict, stress_sweep, write_stress

    if not args.out.is_dir():
        raise SimError(f"output folder {args.out} does not exist")
    axes = restrict(args.axis, args.values)
    scenario = scenario_of(args)
    with tqdm(total=sum(map(len, axes.values())), disable=args.quiet, unit="run") as bar:
        summary = stress_sweep(
            scenario,
            axes,
            args.t_final,
            seed=args.seed,
            tolerance=args.tolerance,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=bar.update,
        )
    json_path, png_path = write_stress(summary, args.out)
    for axis, rows in summary["axes"].items():
        cells = ", ".join(f"{r['value']:g}: {r['outcome']}" for r in rows)
        print(f"{axis}: {cells}")
    print(f"wrote {json_path} and {png_path}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from sim.studies.demo import demo, table

    if not args.out.is_dir():
        raise SimError(f"output folder {args.out} does not exist")
    result = demo(args.out)
    for name, report in result["comparisons"].items():
        late = report["max_ee_deviation_after_settle"]
        print(
            f"compare {name}: max deviation {report['max_ee_deviation']:.3g} m "
            f"({late:.3g} m after t = {report['settle_time']} s), "
            f"same scheme {report['same_scheme_max_deviation']:.3g} m"
        )
    for video in result["videos"].values():
        print(
            f"video {video['path']}: {video['frames']} frames, "
            f"contacts shown in {video['contact_frames']}"
        )
    print(table(result["rows"]))
    print(f"outputs in {args.out}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from sim.outputs.render import bench_render
    from sim.outputs.report import check_writable, write_json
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


COMMANDS = {
    "run": _cmd_run,
    "figure": _cmd_figure,
    "compare": _cmd_compare,
    "stress": _cmd_stress,
    "demo": _cmd_demo,
    "bench": _cmd_bench,
    "render": cmd_render,
    "sweep": cmd_sweep,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    try:
        args = build_parser().parse_args(argv)
        return COMMANDS[args.command](args)
    except (SimError, ParameterError) as err:
        if debug:
            raise
        print(f"error: {err}", file=sys.stderr)
        return 1 if isinstance(err, RunFailed) else 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of stdout went away (`| head`): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
