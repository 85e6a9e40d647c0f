"""Physics under stress: how much margin the paper's scheme has on a real arm.

Four axes, each a `Stress` field swept over a ladder of values while the others stay
ideal: torque limits (saturating motors), model mismatch (the controller's inverse
dynamics with masses off by a factor), measurement noise on q and omega (seeded), and a
coarser control rate (the controller updated every k physics steps). Every point runs the
scenario's own start on the runner the physics maps use (`sim.studies.judged_runs`), judged the
same way; `sim.studies.stress_grid` crosses the axes over many starts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from sim.errors import SimError
from sim.json_document import INLINE, JsonObject
from sim.outcome import REACH_TOLERANCE
from sim.outputs.figure import save_figure
from sim.outputs.files import write_json
from sim.outputs.names import exact, output_stem
from sim.outputs.report import versions
from sim.physics.stress import Stress
from sim.scenario import Scenario
from sim.studies.judged_runs import JUDGED, CellRun, own_cell, run_cells
from sim.value_checks import is_number

# Default ladders. Noise on omega is 10x that on q: rates are differentiated positions.
AXES: dict[str, tuple[float, ...]] = {
    "torque_limit": (500.0, 1000.0, 2000.0, 5000.0, 10000.0, 20000.0),  # [N m], every motor
    "mass_scale": (0.5, 0.8, 0.9, 1.1, 1.25, 2.0),
    "noise": (1e-6, 1e-5, 1e-4, 1e-3),  # std on q [rad]
    "control_every": (1, 2, 5, 10, 20),
}
AXIS_UNITS = {
    "torque_limit": "torque limit [N m]",
    "mass_scale": "controller mass / true mass",
    "noise": "noise std on q [rad] (omega: 10x)",
    "control_every": "physics steps per control update",
}


# A point of an axis: one number, or for torque_limit one per joint.
AxisValue = float | tuple[float, ...]


def value_text(value: AxisValue) -> str:
    """A point of an axis as the command line writes it: `2000`, or per joint `2000:500`."""
    return ":".join(exact(v) for v in np.atleast_1d(value))


def stress_at(point: dict[str, AxisValue], seed: int, joints: int) -> Stress:
    """The `Stress` with each axis of `point` at its value and the others ideal, for an
    arm of `joints` joints (one torque limit is every joint's).

    Raises:
        SimError: An axis is unknown, a value per joint is given to an axis other than
            torque_limit or its count is neither one nor `joints`, or a control_every
            value is not whole.
    """
    stress = Stress()
    for axis, value in point.items():
        if axis not in AXES:
            raise SimError(f"stress axis '{axis}' unknown; allowed: {', '.join(AXES)}")
        if axis == "torque_limit":
            stress = replace(stress, torque_limit=tuple(map(float, np.atleast_1d(value))))
            continue
        if isinstance(value, tuple):
            raise SimError(f"only torque_limit takes a value per joint, not {axis}: {value}")
        if axis == "mass_scale":
            stress = replace(stress, mass_scale=value)
        elif axis == "noise":
            stress = replace(stress, noise=(value, 10 * value), seed=seed)
        else:
            if value != int(value):
                raise SimError(f"control_every values must be whole numbers, got {value}")
            stress = replace(stress, control_every=int(value))
    return stress.for_joints(joints)


@dataclass(frozen=True, kw_only=True)
class StressHeader:
    """What every stress summary starts with: the scenario, the run and how it is judged.

    Attributes:
        scenario: Scenario name.
        avoidance: The avoidance variant.
        law: The law's description (`Scenario.law_description`).
        t_final: End of every run [s].
        tolerance: Distance to the target that counts as reached [m].
        seed: Seed of the measurement noise (and of a grid's starts).
        judged: How a run's outcome is decided (`sim.studies.judged_runs.JUDGED`).
        versions: Versions that decide the numbers.
    """

    scenario: str
    avoidance: str
    law: JsonObject
    t_final: float
    tolerance: float
    seed: int
    judged: str = JUDGED
    versions: dict[str, str] = field(default_factory=versions)

    @classmethod
    def of(cls, scenario: Scenario, t_final: float, tolerance: float, seed: int) -> StressHeader:
        """The header of a summary of `scenario`'s runs to `t_final` [s]."""
        return cls(
            scenario=scenario.name,
            avoidance=scenario.variant,
            law=scenario.law_description(),
            t_final=t_final,
            tolerance=tolerance,
            seed=seed,
        )


@dataclass(frozen=True)
class StressPoint:
    """One value of one axis and the run from the scenario's own start under it.

    Attributes:
        value: The axis' value (its unit in `AXIS_UNITS`), per joint where given so.
        stress: The whole stress of the run.
        run: The judged run (written in place).
    """

    value: AxisValue
    stress: Stress
    run: CellRun = field(metadata=INLINE)


@dataclass(frozen=True)
class StressSweep:
    """The stress ladders: each axis' points in value order.

    Attributes:
        header: The scenario, the runs and how they are judged (written in place).
        axes: Per axis, its points.
    """

    header: StressHeader = field(metadata=INLINE)
    axes: dict[str, list[StressPoint]]


def stress_sweep(
    scenario: Scenario,
    axes: dict[str, tuple[AxisValue, ...]],
    t_final: float,
    seed: int = 0,
    tolerance: float = REACH_TOLERANCE,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Any = None,
) -> StressSweep:
    """Run every point of every axis; the points by axis, in value order."""
    points = [(axis, value) for axis, values in axes.items() for value in values]
    joints = scenario.geometry.joints
    cells = [own_cell(scenario, stress_at({a: v}, seed, joints)) for a, v in points]
    results = run_cells(scenario, cells, t_final, tolerance, workers, scheduler, progress, 1)
    by_axis: dict[str, list[StressPoint]] = {axis: [] for axis in axes}
    for (axis, value), cell, result in zip(points, cells, results, strict=True):
        by_axis[axis].append(StressPoint(value, cell.stress, result))
    return StressSweep(StressHeader.of(scenario, t_final, tolerance, seed), by_axis)


def plot_stress(sweep: StressSweep, path: Path) -> None:
    """Final distance and smallest clearance against each axis; failures marked. A point
    of torque limits per joint stands at its largest."""
    axes = sweep.axes
    fig, grid = plt.subplots(1, len(axes), figsize=(4.2 * len(axes), 3.8), layout="constrained")
    for ax, (axis, points) in zip(np.atleast_1d(grid), axes.items(), strict=True):
        values = [float(np.max(p.value)) for p in points]
        ax.semilogy(
            values,
            [_floor(p.run.final_distance, 1e-9) for p in points],
            "o-",
            label="final distance [m]",
        )
        ax.semilogy(
            values,
            [_floor(p.run.min_clearance, 1e-6) for p in points],
            "s--",
            label="smallest clearance [m]",
        )
        for p in points:
            if p.run.outcome != "reached":
                ax.axvline(float(np.max(p.value)), color="tab:red", alpha=0.25, lw=6)
        if axis != "mass_scale":
            ax.set_xscale("log")
        ax.set_xlabel(AXIS_UNITS[axis])
        ax.set_title(f"{axis} (red: not reached)")
        ax.grid(alpha=0.3, which="both")
    np.atleast_1d(grid)[0].legend(fontsize=8)
    h = sweep.header
    fig.suptitle(f"{h.scenario}, {h.avoidance} avoidance: physics under stress")
    save_figure(fig, path)


def _floor(value: float | None, low: float) -> float:
    """A value for a log axis: at least `low`; NaN (no point) where there is none."""
    return math.nan if value is None else max(value, low)


def write_stress(sweep: StressSweep, paths: tuple[Path, Path]) -> None:
    """The sweep's JSON and PNG, at `stress_paths`."""
    write_json(paths[0], sweep)
    plot_stress(sweep, paths[1])


def stress_paths(scenario: Scenario, out: Path, *options: str) -> tuple[Path, Path]:
    """Where a stress sweep of `scenario` writes its JSON and PNG: NAME-VARIANT-LAW-stress
    and the options that changed it (`sim.outputs.names`)."""
    stem = output_stem(scenario, "stress", *options)
    return out / f"{stem}.json", out / f"{stem}.png"


def parse_values(
    axis: str, text: str, joints: int, flag: str = "--values"
) -> tuple[AxisValue, ...]:
    """'1,2,5' as the values of an axis (given by option `flag`), each checked by building
    its Stress for an arm of `joints` joints; a torque limit per joint is 'T1:T2:...'."""
    try:
        values = tuple(_value(v) for v in text.split(","))
    except ValueError:
        raise SimError(f"{flag} must be numbers separated by commas, got '{text}'") from None
    if not all(is_number(v) for value in values for v in np.atleast_1d(value)):
        raise SimError(f"{flag} must be finite numbers, got '{text}'")
    if len(set(values)) < len(values):  # the same runs twice: a point of the grid repeated
        raise SimError(f"{flag} must be different values, got '{text}'")
    for value in values:
        stress_at({axis: value}, 0, joints)
    return values


def _value(text: str) -> AxisValue:
    """One point's text: a number, or numbers joined by ':' (one per joint)."""
    numbers = tuple(float(v) for v in text.split(":"))
    return numbers[0] if len(numbers) == 1 else numbers


def restrict(
    axis: str | None, values: str | None, joints: int
) -> dict[str, tuple[AxisValue, ...]]:
    """The axes to sweep from the command line's --axis and --values, for an arm of
    `joints` joints."""
    if axis is None:
        if values is not None:
            raise SimError("--values needs --axis")
        return dict(AXES)
    if axis not in AXES:
        raise SimError(f"stress axis '{axis}' unknown; allowed: {', '.join(AXES)}")
    return {axis: AXES[axis] if values is None else parse_values(axis, values, joints)}
