"""`python -m sim run`: one run of a scenario (or of a report), its summary and files."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from sim.choices import INTEGRATORS, MODES
from sim.cli.args import (
    add_law,
    add_scenario,
    add_stress,
    check_outputs,
    positive_float,
    scenario_of,
    stress_of,
)
from sim.errors import OptionError, ScenarioError
from sim.input_files import parse_document, read_text
from sim.json_document import Document
from sim.outputs.files import all_or_nothing
from sim.outputs.report import RunReport, joint_values


def add_parser(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Add the `run` sub-command."""
    p = subparsers.add_parser("run", help="run a scenario and report on it")
    add_scenario(p, optional=True)
    add_law(p)
    p.add_argument(
        "--from-report", type=Path, help="run again what this JSON run report describes"
    )
    p.add_argument("--mode", choices=MODES, default="kinematic")
    p.add_argument("--t-final", type=positive_float, help="end time [s] (default 40)")
    p.add_argument("--dt", type=positive_float, help="physics timestep [s] (dynamic)")
    p.add_argument(
        "--integrator", choices=INTEGRATORS, default="euler", help="MuJoCo integrator (dynamic)"
    )
    p.add_argument(
        "--fk-start",
        action="store_true",
        help="kinematic: start x1, x2 at FK(theta) rather than the scenario's printed values",
    )
    p.add_argument("--json", type=Path, help="write the run report here")
    p.add_argument("--trajectory", type=Path, help="write the trajectory CSV here")
    add_stress(p)


@all_or_nothing()
def main(args: argparse.Namespace) -> int:
    """Run, print the summary, write the files; 0 when the run reached its end, else 1."""
    from sim.outputs.files import trajectory_csv, write_json, write_text
    from sim.runner import rerun_plan, run, run_settings

    if (args.scenario is None) == (args.from_report is None):
        raise OptionError("run: give either SCENARIO or --from-report PATH, not both or neither")
    _check_flags(args)
    outputs = {"--json": args.json, "--trajectory": args.trajectory}
    if args.from_report is not None:
        scenario, settings = rerun_plan(_read_report(args.from_report))
        check_outputs(outputs, scenario, report=args.from_report)
        result = run_settings(scenario, settings)
    else:
        scenario = scenario_of(args)
        check_outputs(outputs, scenario)
        result = run(
            scenario,
            args.mode,
            t_final=args.t_final,
            dt=args.dt,
            integrator=args.integrator,
            fk_start=args.fk_start,
            stress=stress_of(args),
        )
    print(summary_text(result.report))
    if args.json:
        write_json(args.json, result.report)
    if args.trajectory:
        write_text(args.trajectory, trajectory_csv(result.trajectory))
    return 0 if result.ok else 1


# Flags that only some runs use, each with its default (what "not given" looks like).
_RUN_FLAGS = {
    "mode": "kinematic",
    "t_final": None,
    "dt": None,
    "integrator": "euler",
    "fk_start": False,
    "law": None,
    "avoidance": None,
}
_STRESS_FLAGS = {
    "torque_limit": None,
    "mass_scale": 1.0,
    "noise": (0.0, 0.0),
    "seed": 0,
    "control_every": 1,
}


def _check_flags(args: argparse.Namespace) -> None:
    """Refuse flags that cannot mean what they say for this run (one line, exit 2).

    --from-report repeats the report's run as it was: no flag may change it. A kinematic
    run has no timestep, integrator or stress; a dynamic run always starts at FK(theta).
    """
    given = [
        name
        for name, default in {**_RUN_FLAGS, **_STRESS_FLAGS}.items()
        if getattr(args, name) != default
    ]
    flags = ", ".join("--" + name.replace("_", "-") for name in given)
    if args.from_report is not None and given:
        raise OptionError(
            f"run --from-report repeats the report's run as it was; {flags} cannot be given "
            "with it (edit the report's settings instead)"
        )
    if args.mode == "kinematic":
        dynamic_only = [n for n in given if n in ("dt", "integrator", *_STRESS_FLAGS)]
        if dynamic_only:
            names = ", ".join("--" + n.replace("_", "-") for n in dynamic_only)
            raise OptionError(f"{names}: for --mode dynamic only (a kinematic run is LSODA's)")
    elif args.fk_start:
        raise OptionError("--fk-start: for --mode kinematic only (dynamic runs start at FK)")


def summary_text(report: RunReport) -> str:
    """A few lines on a run for the terminal."""
    s = report.summary
    fmt = {k: "not reached" if v is None else f"{v:g} s" for k, v in s.time_to_reach.items()}
    verdict = s.verdict
    # Where the outcome is not how the run stood at its end (a contact, a torque limit),
    # that end is said too; a stopped run says its stop below.
    end = f" (at its end {verdict.flags.end})" if verdict.flags.stop is None else ""
    lines = [
        f"{report.scenario} ({report.mode}, {report.avoidance} avoidance, {report.law['name']} "
        f"law), t = 0..{s.t_end:g} s: {verdict.outcome}"
        + (end if verdict.outcome != verdict.flags.end else ""),
        f"  final distance to target {s.final.distance:.3g} m; reached within "
        + ", ".join(f"{k} m: {v}" for k, v in fmt.items()),
    ]
    if s.distance_at:
        at = ", ".join(f"t = {k} s: {v:.3g} m" for k, v in s.distance_at.items())
        lines.append(f"  distance at {at}")
    V = s.V
    lines.append(
        f"  V {V.initial:.4g} -> {V.final:.3g}, "
        + ("nonincreasing" if V.monotone else f"ROSE by up to {V.largest_increase:.3g}")
    )
    if len(s.final.q) > 2:  # a redundant arm: the end-effector does not fix the posture
        posture = joint_values(np.degrees(s.final.q), ".4g")
        lines.append(f"  final posture theta = {posture} deg")
    if s.min_W:  # a law from a file may keep no barriers of its own
        name, value = min(s.min_W.items(), key=lambda kv: kv[1])
        lines.append(f"  smallest avoidance function: {name} = {value:.4g}")
    if s.physics is not None:
        d = s.physics
        pair, clearance = min(d.min_clearance.items(), key=lambda kv: kv[1])
        tau = d.max_abs_torque
        peak = "none applied" if tau is None else f"{joint_values(tau, '.4g')} N m"
        lines.append(
            f"  contacts {d.contact_count}; smallest clearance {pair} {clearance:.4g} m; "
            f"peak torques {peak}"
        )
        for note, n in d.law_notes.items():
            lines.append(
                f"  the law {note}: {n.updates} control updates, first at t = {n.first_t:g} s"
            )
    if s.stop is not None:
        lines.append(f"  STOPPED: {s.stop}")
    return "\n".join(lines)


def _read_report(path: Path) -> Document:
    label = f"report {path}"
    text = read_text(path, label, ScenarioError)
    report = parse_document(json.loads, text, label, "JSON", ScenarioError)
    if not isinstance(report, dict):
        raise ScenarioError(f"report {path} is not a run report (a JSON object)")
    return report
