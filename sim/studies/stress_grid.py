"""Stress grids: stress axes crossed (for example torque limit x noise), each point run
from a sample of starts on the runner the physics maps share (`sim.studies.cells`).

Where the stress ladders (`sim.studies.stress`) ask how far one axis can go from the
scenario's own start, a grid asks how two kinds of trouble combine, and over many starts:
the starts are the scenario's own and `samples` seeded configurations at rest inside
D(V) (`sim.studies.sweep.domain.random_configurations`). Each point gets its counts per
outcome, one letter per start, and the W_i at which its runs stopped.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from sim.common import MAX_RUNS, require_at_most
from sim.errors import OptionError
from sim.outcome import LETTERS, OUTCOMES, legend
from sim.outputs.figure import save_figure
from sim.outputs.files import write_json
from sim.physics.stress import Stress
from sim.scenario import Scenario
from sim.studies.cells import IDEAL, Cell, own_cell, run_cells
from sim.studies.stress import AXES, AXIS_UNITS, parse_values, stress_at, stress_header
from sim.studies.sweep.domain import random_configurations

MAX_CROSSED = 2  # axes a grid crosses: its figure is a table of rows and columns


def crossed_axes(specs: list[str]) -> dict[str, tuple[float, ...]]:
    """'AXIS=V1,V2,...' texts (--cross) as the grid's axes, in the order given.

    Raises:
        OptionError: A text is not of that form, names an unknown axis or one twice,
            or there are more than `MAX_CROSSED` axes.
    """
    axes: dict[str, tuple[float, ...]] = {}
    for spec in specs:
        axis, sep, values = spec.partition("=")
        if not sep or not values:
            raise OptionError(f"--cross must be AXIS=V1,V2,..., got '{spec}'")
        if axis not in AXES:
            raise OptionError(f"stress axis '{axis}' unknown; allowed: {', '.join(AXES)}")
        if axis in axes:
            raise OptionError(f"--cross names '{axis}' twice")
        axes[axis] = parse_values(axis, values, f"--cross {axis}")
    if not 1 <= len(axes) <= MAX_CROSSED:
        raise OptionError(f"--cross takes 1 to {MAX_CROSSED} axes, got {len(axes)}")
    return axes


def grid_cells(
    scenario: Scenario, axes: dict[str, tuple[float, ...]], samples: int, seed: int
) -> tuple[list[dict[str, float]], list[Cell], int]:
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
    for stress in [*(stress_at(point, seed) for point in points), IDEAL]:
        cells.append(own_cell(scenario, stress))
        cells.extend(Cell((float(a), float(b)), (0.0, 0.0), stress) for a, b in q)
    return points, cells, samples + 1


def stress_grid(
    scenario: Scenario,
    axes: dict[str, tuple[float, ...]],
    samples: int,
    t_final: float,
    seed: int,
    tolerance: float,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int], object] | None = None,
) -> dict[str, Any]:
    """Run every point of the crossed axes from every start; the JSON summary.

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
        Points in row-major order of `axes`, each with its stress, counts and letters.
    """
    points, cells, per_point = grid_cells(scenario, axes, samples, seed)
    runs = run_cells(scenario, cells, t_final, tolerance, workers, scheduler, progress)
    blocks = [(runs[k : k + per_point], cells[k].stress) for k in range(0, len(runs), per_point)]
    rows = [{"values": point, **_block(*b)} for point, b in zip(points, blocks, strict=False)]
    ideal = blocks[-1][0]
    starts = [(c.q, c.w) for c in cells[:per_point]]
    return {
        "kind": "stress-grid",
        **stress_header(scenario, t_final, tolerance, seed),
        "axes": {axis: list(values) for axis, values in axes.items()},
        "legend": legend(),
        "starts": {
            "count": per_point,
            "first": "the scenario's own start; the others at rest, seeded, inside D(V)",
            "theta_deg": [np.degrees(q).round(4).tolist() for q, _ in starts],
            "initial_min_W": [r["initial_min_W"] for r in ideal],
            "ideal_peak_torque": [
                max(r["max_abs_torque"]) if r.get("max_abs_torque") else None for r in ideal
            ],
        },
        "ideal": _block(*blocks[-1]),
        "points": rows,
    }


def _block(mine: list[dict[str, Any]], stress: Stress) -> dict[str, Any]:
    """The summary of one point's runs under `stress`, one per start."""
    found = [r["outcome"] for r in mine]
    final = [r["final_distance"] for r in mine if r["final_distance"] is not None]
    stopped = [r["stop"]["function"] for r in mine if "function" in r.get("stop", {})]
    return {
        "stress": stress.as_json(),
        "counts": {o: found.count(o) for o in OUTCOMES},
        "outcomes": "".join(LETTERS[o] for o in found),
        "own_start": {"outcome": found[0], "final_distance": mine[0]["final_distance"]},
        "median_final_distance": float(np.median(final)) if final else None,
        # Where runs stopped, whatever their outcome (a contact's run stops too).
        "stopped_by_W": {name: stopped.count(name) for name in sorted(set(stopped))},
        "errors": [r["error"] for r in mine if "error" in r],
    }


def plot_stress_grid(summary: dict[str, Any], path: Path) -> None:
    """A table over the crossed axes: share of starts reached, and what the others did."""
    import matplotlib.pyplot as plt

    names = list(summary["axes"])
    first = summary["axes"][names[0]]
    second = summary["axes"][names[1]] if len(names) > 1 else [None]
    share = np.array(
        [p["counts"]["reached"] / summary["starts"]["count"] for p in summary["points"]]
    ).reshape(len(first), len(second))
    fig, ax = plt.subplots(
        figsize=(2.2 + 1.9 * len(second), 1.6 + 0.9 * len(first)), layout="constrained"
    )
    image = ax.imshow(share, cmap="RdYlGn", vmin=0.0, vmax=1.0, origin="lower", aspect="auto")
    for k, point in enumerate(summary["points"]):
        i, j = divmod(k, len(second))
        others = sorted(
            ((n, o) for o, n in point["counts"].items() if o != "reached" and n),
            reverse=True,
        )
        lines = [f"reached {point['counts']['reached']}/{summary['starts']['count']}"]
        lines += [f"{o} {n}" for n, o in others[:2]]
        ax.text(j, i, "\n".join(lines), ha="center", va="center", fontsize=8)
    ax.set_yticks(range(len(first)), [f"{v:g}" for v in first])
    ax.set_ylabel(AXIS_UNITS[names[0]])
    if len(names) > 1:
        ax.set_xticks(range(len(second)), [f"{v:g}" for v in second])
        ax.set_xlabel(AXIS_UNITS[names[1]])
    else:
        ax.set_xticks([])
    fig.colorbar(image, ax=ax, label="share of starts reached")
    ax.set_title(
        f"{summary['scenario']} ({summary['avoidance']}): {summary['starts']['count']} starts "
        f"a point, t = 0..{summary['t_final']:g} s",
        fontsize=10,
    )
    save_figure(fig, path)


def stress_grid_paths(name: str, variant: str, law: str, out: Path) -> tuple[Path, Path]:
    """Where a stress grid of scenario `name`, `variant`, writes its JSON and PNG."""
    stem = f"stress-grid-{name}-{variant}" + ("" if law == "lyapunov" else f"-{law}")
    return out / f"{stem}.json", out / f"{stem}.png"


def write_stress_grid(summary: dict[str, Any], law: str, out: Path) -> tuple[Path, Path]:
    """`stress-grid-NAME-VARIANT[-LAW].json` and `.png` in `out`, `law` as names give it."""
    json_path, png_path = stress_grid_paths(summary["scenario"], summary["avoidance"], law, out)
    write_json(json_path, summary)
    plot_stress_grid(summary, png_path)
    return json_path, png_path
