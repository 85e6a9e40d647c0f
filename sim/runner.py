"""Run a scenario in either mode and report on it: the Python API behind `python -m sim`."""

from __future__ import annotations

import reprlib
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from sim.choices import INTEGRATORS, MODES, Integrator, Mode
from sim.errors import OptionError, ScenarioError
from sim.folders import MODELS_DIR
from sim.integrate.kinematic import ATOL, METHOD, RTOL, fk_residual, simulate_kinematic
from sim.integrate.options import BatchOptions
from sim.json_document import READABLE_SCHEMAS, Document
from sim.limits import MAX_SAMPLES, MAX_STEPS, MAX_T_FINAL, OUTPUT_STEP
from sim.outcome import EndState
from sim.outputs.report import (
    FkResidual,
    InitialState,
    PhysicsSettings,
    RunReport,
    SolverSettings,
    Summary,
    project_path,
    versions,
)
from sim.physics.loop import DynamicOptions, simulate_dynamic
from sim.physics.stress import Stress
from sim.scenario import Scenario, parse_scenario
from sim.settings import RunSettings
from sim.trajectory import Trajectory
from sim.value_checks import is_positive, require_at_most


@dataclass(frozen=True)
class RunResult:
    """A finished run.

    Attributes:
        scenario: The scenario as run (variant included).
        mode: "kinematic" or "dynamic".
        trajectory: The sampled trajectory.
        report: The run report (what `--json` writes).
    """

    scenario: Scenario
    mode: Mode
    trajectory: Trajectory
    report: RunReport

    @property
    def ok(self) -> bool:
        """True when the run reached t_final without leaving D(V) or failing."""
        return self.trajectory.stop is None


def run(
    scenario: Scenario,
    mode: Mode = "kinematic",
    *,
    t_final: float | None = None,
    dt: float | None = None,
    integrator: Integrator = "euler",
    fk_start: bool = False,
    output_step: float = OUTPUT_STEP,
    stress: Stress | None = None,
) -> RunResult:
    """Run a scenario.

    Args:
        scenario: What to run.
        mode: "kinematic" (system (4) by SciPy) or "dynamic" (MuJoCo rigid body).
        t_final: End time [s]; the scenario's when None.
        dt: Physics timestep of a dynamic run [s]; the scenario's when None.
        integrator: MuJoCo integrator of a dynamic run: euler, implicitfast or rk4.
        fk_start: Kinematic mode: start x1, x2 at FK(theta0) even when the scenario
            prints its own (dynamic runs always start there: MuJoCo has no x1, x2).
        output_step: Sampling step of the trajectory [s]; a dynamic run samples every
            round(output_step / dt) steps.
        stress: Dynamic runs: torque limits, model mismatch, measurement noise, a
            coarser control rate; None for the ideal loop.

    Returns:
        The run and its report.

    Raises:
        OptionError: An argument is outside what is allowed.
    """
    settings = RunSettings(
        mode=mode,
        t_final=scenario.t_final if t_final is None else t_final,
        dt=scenario.dt if dt is None else dt,
        integrator=integrator,
        fk_start=fk_start,
        output_step=output_step,
        stress=(stress or Stress()) if mode == "dynamic" else stress,
    )
    return run_settings(scenario, settings)


def run_settings(scenario: Scenario, settings: RunSettings) -> RunResult:
    """Run a scenario as `settings` say (see `run`).

    Raises:
        OptionError: A setting is outside what is allowed.
    """
    s = settings
    if s.stress is not None:  # what a report stores: one torque limit per joint
        s = replace(s, stress=s.stress.for_joints(scenario.geometry.joints))
    if s.mode not in MODES:
        raise OptionError(f"mode '{s.mode}' unknown; allowed: {', '.join(MODES)}")
    if s.mode == "dynamic" and s.fk_start:  # as the command line refuses --fk-start with it
        raise OptionError("fk_start is for a kinematic run; a dynamic run always starts at FK")
    if s.mode == "kinematic" and s.stress is not None:
        raise OptionError(
            "torque limits, mass scale, noise and control rate are for --mode dynamic"
        )
    for name, value in (("t_final", s.t_final), ("dt", s.dt), ("output step", s.output_step)):
        if not is_positive(value):
            raise OptionError(f"{name} must be a finite number > 0, got {value!r}")
    if not s.output_step <= s.t_final <= MAX_T_FINAL:
        raise OptionError(
            f"t_final = {s.t_final} s is outside what is allowed: "
            f"{s.output_step} (the output step) <= t_final <= {MAX_T_FINAL:g}"
        )
    if s.t_final > scenario.t_final and any(d.moving for d in scenario.obstacles):
        replace(scenario, t_final=s.t_final)  # validated again: may an obstacle cover the target?
    if s.integrator not in INTEGRATORS:
        raise OptionError(
            f"integrator '{s.integrator}' unknown; allowed: {', '.join(INTEGRATORS)}"
        )
    if s.mode == "dynamic" and s.dt > s.output_step:
        raise OptionError(f"dt = {s.dt} must not exceed the output step {s.output_step}")
    if s.mode == "dynamic":  # before the steps per output sample are counted (inf for 5e-324)
        require_at_most("t_final / dt", s.t_final / s.dt, MAX_STEPS, "physics steps")
    require_at_most("t_final / output step", s.t_final / s.output_step, MAX_SAMPLES, "samples")
    controller = scenario.control_law()
    residual: FkResidual | None = None
    solver: SolverSettings | None = None
    physics: PhysicsSettings | None = None
    end: EndState | None = None  # the kinematic model's own judge; else `Summary.of`'s
    if s.mode == "kinematic":
        fk_start = s.fk_start or scenario.entry.kinematic_fk_start
        x0 = scenario.initial_state(fk_start)
        trajectory = simulate_kinematic(controller, x0, s.t_final, s.output_step)
        solver = SolverSettings(METHOD, RTOL, ATOL)
        ee_source = "fk" if fk_start or scenario.ee0 is None else "scenario"
        distance = fk_residual(trajectory, scenario.geometry)
        residual = FkResidual(
            initial=float(distance[0]),
            max_change=float(np.max(np.abs(distance - distance[0]))),
        )
        # Here, not at the top: a dynamic run loads none of the compiled integrator.
        from sim.integrate.judge import kinematic_end

        end = kinematic_end(controller, trajectory, BatchOptions())
    else:
        stress = s.stress or Stress()
        options = DynamicOptions(s.dt, s.integrator, s.output_step, stress)
        trajectory = simulate_dynamic(scenario, controller, s.t_final, options)
        physics = PhysicsSettings(s.dt, s.integrator, scenario.gravity, stress)
        ee_source = "fk"
    files = scenario.model_files()
    report = RunReport(
        scenario=scenario.name,
        source=project_path(scenario.source),
        mode=s.mode,
        avoidance=scenario.variant,
        law=scenario.law_description(),
        t_final=s.t_final,
        target=(scenario.target.x, scenario.target.y),
        solver=solver,
        physics=physics,
        initial=InitialState(
            theta=list(scenario.theta0),
            omega=list(scenario.omega0),
            ee=trajectory.p[0].tolist(),
            ee_source=ee_source,
        ),
        summary=Summary.of(trajectory, (scenario.target.x, scenario.target.y), end=end),
        fk_residual=residual,
        settings=s,
        scenario_resolved=scenario.resolved(),
        model_sha256=files.sha256(),
        versions=versions(),
        model_includes_sha256=files.include_sha256(),
    )
    return RunResult(scenario, s.mode, trajectory, report)


def rerun(report: Document) -> RunResult:
    """Run again what a JSON run report describes, from the report alone.

    Raises:
        ScenarioError: The report lacks what a rerun needs, or its model files have changed.
        OptionError: Its settings are not valid.
    """
    return run_settings(*rerun_plan(report))


def rerun_plan(report: Document) -> tuple[Scenario, RunSettings]:
    """The scenario and settings a JSON run report describes (what `rerun` runs), its
    model and every file that includes checked against the hashes the report records.

    A report of every schema in `READABLE_SCHEMAS` is read, one without `schema_version`
    as schema 1 (written before the key): what a rerun needs is the same in each.

    Raises:
        ScenarioError: The report lacks what a rerun needs, or its model files have changed.
        OptionError: Its settings are not valid.
    """
    schema = report.get("schema_version", 1)
    if type(schema) is not int or schema not in READABLE_SCHEMAS:
        raise ScenarioError(
            f"report field 'schema_version': got {reprlib.repr(schema)}; allowed: "
            f"{', '.join(map(str, READABLE_SCHEMAS))} (the schemas this version reads)"
        )
    document = _field(report, "scenario_resolved", dict, "the resolved scenario, an object")
    source = _field(report, "source", str, "the scenario file's path, a string")
    settings = _field(report, "settings", dict, "the run's settings, an object")
    scenario = parse_scenario(document, MODELS_DIR.parent / source)
    files = scenario.model_files()
    recorded = (report.get("model_sha256"), report.get("model_includes_sha256", {}))
    if (files.sha256(), files.include_sha256()) != recorded:
        raise ScenarioError(
            f"{scenario.model_label} or a file it includes has changed since the report was made"
        )
    given = RunSettings.from_json(settings)
    limit = None if given.stress is None else given.stress.torque_limit
    joints = scenario.geometry.joints
    # A report stores one limit per joint (`run_settings`): another count is not a report's.
    if limit is not None and len(limit) != joints:
        raise OptionError(
            f"report field 'settings.stress.torque_limit': got {list(limit)}; allowed: "
            f"{joints} numbers > 0, one per joint, as a report stores them"
        )
    return scenario, given


def _field(report: Document, key: str, kind: type, allowed: str) -> Any:
    """The report's field `key`, of type `kind`; one line naming it if missing or not."""
    if key not in report:
        raise ScenarioError(f"not a run report of this project: missing field '{key}'")
    value = report[key]
    if not isinstance(value, kind):
        raise ScenarioError(f"report field '{key}': got {reprlib.repr(value)}; allowed: {allowed}")
    return value
