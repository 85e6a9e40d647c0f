"""Stress grids: stress axes crossed (for example torque limit x noise), each point run
from a sample of starts on the runner the physics maps share (`sim.studies.judged_runs`).

Where the stress ladders (`sim.studies.stress_ladder`) ask how far one axis can go from the
scenario's own start, a grid asks how two kinds of trouble combine, and over many starts:
the starts are the scenario's own and `samples` seeded configurations at rest inside
D(V) (`sim.studies.sweep.domain.random_configurations`). Each point gets its counts per
outcome, one letter per start, and the W_i at which its runs stopped.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from sim.errors import OptionError
from sim.json_document import INLINE, SKIP
from sim.limits import MAX_RUNS
from sim.outcome import LETTERS, Outcome, legend
from sim.outputs.figure import save_figure
from sim.outputs.files import write_json
from sim.outputs.names import output_stem
from sim.physics.stress import Stress
from sim.scenario import Scenario
from sim.studies.judged_runs import (
    IDEAL,
    Cell,
    CellRun,
    law_note_counts,
    outcome_counts,
    own_cell,
    run_cells,
)
from sim.studies.stress_ladder import (
    AXES,
    AXIS_UNITS,
    AxisValue,
    StressHeader,
    parse_values,
    stress_at,
    value_text,
)
from sim.studies.sweep.domain import random_configurations
from sim.value_checks import require_at_most

MAX_CROSSED = 2  # axes a grid crosses: its figure is a table of rows and columns


def crossed_axes(specs: list[str], joints: int) -> dict[str, tuple[AxisValue, ...]]:
    """'AXIS=V1,V2,...' texts (--cross) as the grid's axes, in the order given, for an
    arm of `joints` joints (a torque limit per joint is 'T1:T2:...').

    Raises:
        OptionError: A text is not of that form, names an unknown axis or one twice,
            or there are more than `MAX_CROSSED` axes.
    """
    axes: dict[str, tuple[AxisValue, ...]] = {}
    for spec in specs:
        axis, sep, values = spec.partition("=")
        if not sep or not values:
            raise OptionError(f"--cross must be AXIS=V1,V2,..., got '{spec}'")
        if axis not in AXES:
            raise OptionError(f"stress axis '{axis}' unknown; allowed: {', '.join(AXES)}")
        if axis in axes:
            raise OptionError(f"--cross names '{axis}' twice")
        axes[axis] = parse_values(axis, values, joints, f"--cross {axis}")
    if not 1 <= len(axes) <= MAX_CROSSED:
        raise OptionError(f"--cross takes 1 to {MAX_CROSSED} axes, got {len(axes)}")
    return axes


def grid_cells(
    scenario: Scenario, axes: dict[str, tuple[AxisValue, ...]], samples: int, seed: int
) -> tuple[list[dict[str, AxisValue]], list[Cell], int]:
    """The grid's points, its cells (point major, then start) and starts per point.

    The starts are the scenario's own, then `samples` seeded ones at rest in D(V); the
    noise of every run is seeded with `seed` too. After the points' cells come the same
    starts on the ideal loop: the baseline that says what each stress costs.

    Raises:
        OptionError: More runs than `MAX_RUNS`.
    """
    points = [dict(zip(axes, values, strict=True)) for values in itertools.product(*axes.values())]
    require_at_most("points x starts", (len(points) + 1) * (samples + 1), MAX_RUNS, "runs")
    q = random_configurations(scenario, scenario.controller(), samples, seed)
    cells = []
    joints = scenario.geometry.joints
    for stress in [*(stress_at(point, seed, joints) for point in points), IDEAL]:
        cells.append(own_cell(scenario, stress))
        cells.extend(Cell(tuple(map(float, qk)), stress=stress) for qk in q)
    return points, cells, samples + 1


@dataclass(frozen=True)
class OwnStart:
    """How the run from the scenario's own start ended.

    Attributes:
        outcome: Its outcome (`sim.outcome.OUTCOMES`).
        final_distance: End-effector distance to the target at the end [m]; None when
            the run could not start.
    """

    outcome: Outcome
    final_distance: float | None


@dataclass(frozen=True, kw_only=True)
class PointRuns:
    """The runs of one point of the grid (one per start) under one stress, and what the
    JSON says of them.

    Attributes:
        stress: The point's stress.
        runs: One judged run per start, the scenario's own first (not written).
        counts: Runs per outcome, every outcome listed.
        outcomes: One letter per run (`sim.outcome.LETTERS`), in start order.
        own_start: The run from the scenario's own start.
        median_final_distance: Over the runs that started [m]; None if none did.
        stopped_by_W: Runs stopped by each avoidance function, whatever their outcome
            (a contact's run stops too), by name.
        runs_with_law_notes: Runs whose law gave something up, by kind of note.
        errors: Why MuJoCo or the law refused a run, one per failed run.
    """

    stress: Stress
    runs: list[CellRun] = field(metadata=SKIP)
    counts: dict[str, int]
    outcomes: str
    own_start: OwnStart
    median_final_distance: float | None
    stopped_by_W: dict[str, int]
    runs_with_law_notes: dict[str, int]
    errors: list[str]

    @classmethod
    def of(cls, stress: Stress, runs: list[CellRun]) -> PointRuns:
        """The runs of a point under `stress`, the scenario's own start first."""
        found = [r.outcome for r in runs]
        final = [r.final_distance for r in runs if r.final_distance is not None]
        stopped = [r.stop.function for r in runs if r.stop and r.stop.function]
        return cls(
            stress=stress,
            runs=runs,
            counts=outcome_counts(runs),
            outcomes="".join(LETTERS[o] for o in found),
            own_start=OwnStart(runs[0].outcome, runs[0].final_distance),
            median_final_distance=float(np.median(final)) if final else None,
            stopped_by_W={name: stopped.count(name) for name in sorted(set(stopped))},
            runs_with_law_notes=law_note_counts(runs),
            errors=[r.error for r in runs if r.error is not None],
        )


@dataclass(frozen=True)
class GridPoint:
    """One point of the grid: its values and its runs.

    Attributes:
        values: Each crossed axis' value (its unit in `AXIS_UNITS`).
        runs: The point's runs (written in place).
    """

    values: dict[str, AxisValue]
    runs: PointRuns = field(metadata=INLINE)


@dataclass(frozen=True, kw_only=True)
class GridStarts:
    """The starts every point runs from, in the order of each point's runs.

    Attributes:
        count: Starts per point.
        first: Which start comes first, and what the others are.
        theta_deg: Joint angles of each start [deg], to 1e-4 deg.
        initial_min_W: The smallest W_i at each start [m or rad]; None where MuJoCo
            refused the ideal run.
        ideal_peak_torque: Largest |tau| of any motor on each start's ideal run [N m];
            None where it applied none.
    """

    count: int
    first: str = "the scenario's own start; the others at rest, seeded, inside D(V)"
    theta_deg: list[list[float]]
    initial_min_W: list[float | None]
    ideal_peak_torque: list[float | None]

    @classmethod
    def of(cls, cells: Sequence[Cell], ideal: PointRuns) -> GridStarts:
        """The starts of `cells` (one point's) and their runs on the ideal loop."""
        return cls(
            count=len(cells),
            theta_deg=[np.degrees(c.q).round(4).tolist() for c in cells],
            initial_min_W=[r.initial_min_W for r in ideal.runs],
            ideal_peak_torque=[
                max(r.max_abs_torque) if r.max_abs_torque else None for r in ideal.runs
            ],
        )


@dataclass(frozen=True, kw_only=True)
class StressGrid:
    """Stress axes crossed over a sample of starts.

    Attributes:
        kind: What the summary is, "stress-grid".
        header: The scenario, the runs and how they are judged (written in place).
        axes: Values of each crossed axis.
        legend: Letter -> outcome, for the points' `outcomes`.
        starts: The starts of every point, the scenario's own first.
        ideal: The same starts on the ideal loop, the baseline.
        points: Per point of the grid, row-major in `axes`: its values and runs.
    """

    kind: Literal["stress-grid"] = "stress-grid"
    header: StressHeader = field(metadata=INLINE)
    axes: dict[str, tuple[AxisValue, ...]]
    legend: dict[str, str] = field(default_factory=legend)
    starts: GridStarts
    ideal: PointRuns
    points: list[GridPoint]


def stress_grid(
    scenario: Scenario,
    axes: dict[str, tuple[AxisValue, ...]],
    samples: int,
    t_final: float,
    seed: int,
    tolerance: float,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int], object] | None = None,
) -> StressGrid:
    """Run every point of the crossed axes from every start.

    Args:
        scenario: What each run simulates.
        axes: Values of each crossed axis (`crossed_axes`).
        samples: Starts at rest besides the scenario's own.
        t_final: End of every run [s].
        seed: Seed of the starts and of the measurement noise.
        tolerance: Distance to the target that counts as reached [m].
        workers: Local worker processes (default: cores).
        scheduler: A Dask scheduler address to run on instead.
        progress: Called with the number of runs just finished.

    Returns:
        Points in row-major order of `axes`, each with its runs, and the ideal baseline.
    """
    points, cells, per_point = grid_cells(scenario, axes, samples, seed)
    runs = run_cells(scenario, cells, t_final, tolerance, workers, scheduler, progress)
    blocks = [
        PointRuns.of(cells[k].stress, runs[k : k + per_point])
        for k in range(0, len(runs), per_point)
    ]
    return StressGrid(
        header=StressHeader.of(scenario, t_final, tolerance, seed),
        axes=axes,
        starts=GridStarts.of(cells[:per_point], blocks[-1]),
        ideal=blocks[-1],
        points=[GridPoint(values, block) for values, block in zip(points, blocks, strict=False)],
    )


def plot_stress_grid(grid: StressGrid, path: Path) -> None:
    """A table over the crossed axes: share of starts reached, and what the others did."""
    import matplotlib.pyplot as plt

    names = list(grid.axes)
    first = grid.axes[names[0]]
    second = grid.axes[names[1]] if len(names) > 1 else (None,)
    count = grid.starts.count
    counts = [point.runs.counts for point in grid.points]
    share = np.array([c["reached"] / count for c in counts]).reshape(len(first), len(second))
    fig, ax = plt.subplots(
        figsize=(2.2 + 1.9 * len(second), 1.6 + 0.9 * len(first)), layout="constrained"
    )
    image = ax.imshow(share, cmap="RdYlGn", vmin=0.0, vmax=1.0, origin="lower", aspect="auto")
    for k, point in enumerate(counts):
        i, j = divmod(k, len(second))
        others = sorted(((n, o) for o, n in point.items() if o != "reached" and n), reverse=True)
        lines = [f"reached {point['reached']}/{count}"]
        lines += [f"{o} {n}" for n, o in others[:2]]
        ax.text(j, i, "\n".join(lines), ha="center", va="center", fontsize=8)
    ax.set_yticks(range(len(first)), [value_text(v) for v in first])
    ax.set_ylabel(AXIS_UNITS[names[0]])
    if len(names) > 1:
        ax.set_xticks(range(len(second)), [value_text(v) for v in grid.axes[names[1]]])
        ax.set_xlabel(AXIS_UNITS[names[1]])
    else:
        ax.set_xticks([])
    fig.colorbar(image, ax=ax, label="share of starts reached")
    h = grid.header
    ax.set_title(
        f"{h.scenario} ({h.avoidance}): {count} starts a point, t = 0..{h.t_final:g} s",
        fontsize=10,
    )
    save_figure(fig, path)


def stress_grid_paths(scenario: Scenario, out: Path, *options: str) -> tuple[Path, Path]:
    """Where a stress grid of `scenario` writes its JSON and PNG: NAME-VARIANT-LAW-
    stress-grid and the options that changed it (`sim.outputs.names`)."""
    stem = output_stem(scenario, "stress-grid", *options)
    return out / f"{stem}.json", out / f"{stem}.png"


def write_stress_grid(grid: StressGrid, paths: tuple[Path, Path]) -> None:
    """The grid's JSON and PNG, at `stress_grid_paths`."""
    write_json(paths[0], grid)
    plot_stress_grid(grid, paths[1])
