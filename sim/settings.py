"""The settings of one run: what `sim.run` was asked for, and what repeats it.

A report stores them (its `settings`) and `run --from-report` reads them back
(`RunSettings.from_json`), checked field by field as a scenario file is.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from sim.choices import INTEGRATORS, MODES, Integrator, Mode
from sim.errors import OptionError
from sim.limits import OUTPUT_STEP
from sim.physics.stress import Stress
from sim.value_checks import check_keys, is_number


@dataclass(frozen=True)
class RunSettings:
    """How a scenario is run.

    Attributes:
        mode: "kinematic" (system (4) by SciPy) or "dynamic" (MuJoCo rigid body).
        t_final: End time [s].
        dt: Physics timestep of a dynamic run [s].
        integrator: MuJoCo integrator of a dynamic run.
        fk_start: Kinematic mode: start x1, x2 at FK(theta0) even when the scenario
            prints its own.
        output_step: Sampling step of the trajectory [s].
        stress: Dynamic runs: torque limits, model mismatch, noise, control rate; None
            for a kinematic run.
    """

    mode: Mode
    t_final: float
    dt: float
    integrator: Integrator
    fk_start: bool
    output_step: float
    stress: Stress | None

    @classmethod
    def from_json(cls, data: object) -> RunSettings:
        """Settings from a report's `settings`, each field checked for its type.

        Raises:
            OptionError: A field is missing or not of its type, named in one line.
        """
        if not isinstance(data, dict):
            raise OptionError(f"settings must be a JSON object, got {data!r}")
        # A key this version does not know would be ignored: the rerun would not be the run.
        check_keys(data, [f.name for f in fields(cls)], "settings.", "report", OptionError)
        missing = [k for k in ("mode", "t_final", "dt", "integrator", "fk_start") if k not in data]
        if missing:
            raise OptionError(f"settings lack {', '.join(missing)}")
        for name in ("t_final", "dt", "output_step"):
            if name in data and not is_number(data[name]):
                raise OptionError(f"settings.{name} must be a number, got {data[name]!r}")
        if data["mode"] not in MODES:
            raise OptionError(f"settings.mode must be one of {MODES}, got {data['mode']!r}")
        if data["integrator"] not in INTEGRATORS:
            raise OptionError(
                f"settings.integrator must be one of {INTEGRATORS}, got {data['integrator']!r}"
            )
        if not isinstance(data["fk_start"], bool):
            raise OptionError(f"settings.fk_start must be true or false, got {data['fk_start']!r}")
        stress = data.get("stress")
        return cls(
            mode=data["mode"],
            t_final=float(data["t_final"]),
            dt=float(data["dt"]),
            integrator=data["integrator"],
            fk_start=data["fk_start"],
            output_step=float(data.get("output_step", OUTPUT_STEP)),
            stress=None if stress is None else Stress.from_dict(stress),
        )
