"""Run a scenario in either mode and report on it: the Python API behind `python -m sim`."""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from sim.common import MODELS_DIR
from sim.errors import SimError
from sim.integrate.kinematic import ATOL, METHOD, RTOL, fk_residual, simulate_kinematic
from sim.outputs.report import project_path, trajectory_summary, versions
from sim.physics.loop import INTEGRATORS, DynamicOptions, Stress, simulate_dynamic
from sim.scenario import Scenario, parse_scenario
from sim.trajectory import Trajectory

MODES = ("kinematic", "dynamic")
OUTPUT_STEP = 0.01  # [s]
MAX_T_FINAL = 1e4  # [s]: samples are kept in memory, 1e6 of them at the default step


@dataclass(frozen=True)
class RunResult:
    """A finished run.

    Attributes:
        scenario: The scenario as run (variant included).
        mode: "kinematic" or "dynamic".
        trajectory: The sampled trajectory.
        report: The JSON run report.
    """

    scenario: Scenario
    mode: str
    trajectory: Trajectory
    report: dict[str, Any]

    @property
    def ok(self) -> bool:
        """True when the run reached t_final without leaving D(V) or failing."""
        return self.trajectory.stop is None


def run(
    scenario: Scenario,
    mode: str = "kinematic",
    *,
    t_final: float | None = None,
    dt: float | None = None,
    integrator: str = "euler",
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
        SimError: An argument is outside what is allowed.
    """
    if mode not in MODES:
        raise SimError(f"mode '{mode}' unknown; allowed: {', '.join(MODES)}")
    t_final = scenario.t_final if t_final is None else t_final
    dt = scenario.dt if dt is None else dt
    _positive("t_final", t_final)
    _positive("dt", dt)
    _positive("output step", output_step)
    if not output_step <= t_final <= MAX_T_FINAL:
        raise SimError(
            f"t_final = {t_final} s is outside what is allowed: "
            f"{output_step} (the output step) <= t_final <= {MAX_T_FINAL:g}"
        )
    if integrator not in INTEGRATORS:
        raise SimError(f"integrator '{integrator}' unknown; allowed: {', '.join(INTEGRATORS)}")
    if mode == "kinematic" and stress is not None:
        raise SimError("torque limits, mass scale, noise and control rate are for --mode dynamic")
    if mode == "dynamic" and dt > output_step:
        raise SimError(f"dt = {dt} must not exceed the output step {output_step}")
    controller = scenario.controller()
    report: dict[str, Any] = {
        "scenario": scenario.name,
        "source": project_path(scenario.source),
        "mode": mode,
        "avoidance": scenario.variant,
        "t_final": t_final,
        "target": [scenario.target.x, scenario.target.y],
    }
    if mode == "kinematic":
        x0 = scenario.initial_state(fk_start)
        trajectory = simulate_kinematic(controller, x0, t_final, output_step)
        report["solver"] = {"method": METHOD, "rtol": RTOL, "atol": ATOL}
        ee_source = "fk" if fk_start or scenario.ee0 is None else "scenario"
    else:
        stress = stress or Stress()
        options = DynamicOptions(dt, integrator, output_step, stress)
        trajectory = simulate_dynamic(scenario, controller, t_final, options)
        report["physics"] = {
            "dt": dt,
            "integrator": integrator,
            "gravity": scenario.gravity,
            **stress.as_json(),
        }
        ee_source = "fk"
    report["initial"] = {
        "theta": list(scenario.theta0),
        "omega": list(scenario.omega0),
        "ee": trajectory.p[0].tolist(),
        "ee_source": ee_source,
    }
    report.update(trajectory_summary(trajectory, (scenario.target.x, scenario.target.y)))
    if mode == "kinematic":
        residual = fk_residual(trajectory, scenario.geometry)
        report["fk_residual"] = {
            "initial": float(residual[0]),
            "max_change": float(np.max(np.abs(residual - residual[0]))),
        }
    report["settings"] = {
        "mode": mode,
        "t_final": t_final,
        "dt": dt,
        "integrator": integrator,
        "fk_start": fk_start,
        "output_step": output_step,
        "stress": None if stress is None else stress.as_json(),
    }
    report["scenario_resolved"] = scenario.resolved()
    report["model_sha256"] = hashlib.sha256(scenario.model_path.read_bytes()).hexdigest()
    report["versions"] = versions()
    return RunResult(scenario, mode, trajectory, report)


def rerun(report: dict[str, Any]) -> RunResult:
    """Run again what a run report describes, from the report alone.

    Raises:
        SimError: The report lacks what a rerun needs, or its model file has changed.
    """
    try:
        document, settings, source = (
            report["scenario_resolved"],
            report["settings"],
            report["source"],
        )
        path = MODELS_DIR.parent / source
        scenario = parse_scenario(document, path)
        if hashlib.sha256(scenario.model_path.read_bytes()).hexdigest() != report["model_sha256"]:
            raise SimError(f"model {scenario.model_path} has changed since the report was made")
        return run(
            scenario,
            settings["mode"],
            t_final=settings["t_final"],
            dt=settings["dt"],
            integrator=settings["integrator"],
            fk_start=settings["fk_start"],
            output_step=settings["output_step"],
            stress=Stress.from_dict(settings["stress"]) if settings["stress"] else None,
        )
    except (KeyError, TypeError) as err:
        raise SimError(f"not a run report of this project: missing or bad field {err}") from None


def _positive(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise SimError(f"{name} must be a finite number > 0, got {value!r}")
