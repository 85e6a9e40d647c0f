"""What the summaries of the grid maps, kinematic and physics, share: the map's `grid`
entry (its plane, cells and how many are inside) and its `outcome_grid` (a letter per
cell)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from sim.json_document import INLINE, OMIT_NONE
from sim.outcome import LETTERS, OUTCOMES, Outcome, legend
from sim.studies.sweep.domain import axis_name
from sim.studies.sweep.plan import MapPlan


@dataclass(frozen=True)
class MapGrid:
    """A map's `grid`: its plane, its cells and how many are inside.

    Attributes:
        plane: The first and last cell centre of each varied joint, under
            `theta{k}_deg` (written in place, the map's own keys) [deg].
        at_start_deg: On an arm of more joints, the others' start angles, by joint
            [deg]; None (left out) on a map of every joint.
        cells: Cells per axis.
        inside: How many are inside D(V).
        points: What a cell's start is, where the summary says it.
    """

    plane: dict[str, list[float]] = field(metadata=INLINE)
    at_start_deg: dict[str, float] | None = field(metadata=OMIT_NONE)
    cells: list[int]
    inside: int
    points: str | None = field(default=None, metadata=OMIT_NONE)

    @classmethod
    def of(cls, plan: MapPlan, points: str | None = None) -> MapGrid:
        """The grid of the map `plan` plans, and what a cell's start is (`points`)."""
        scenario, axes, inside = plan.scenario, plan.axes, plan.inside
        others = [k for k in range(scenario.geometry.joints) if k not in axes]
        return cls(
            plane={
                f"{axis_name(k)}_deg": np.degrees([c[0], c[-1]]).round(6).tolist()
                for k, c in zip(axes, (plan.first, plan.second), strict=True)
            },
            # Only then: a map of two joints has no joint off its plane.
            at_start_deg={
                axis_name(k): round(float(np.degrees(scenario.theta0[k])), 6) for k in others
            }
            or None,
            cells=list(inside.shape),
            inside=int(inside.sum()),
            points=points,
        )


@dataclass(frozen=True)
class OutcomeGrid:
    """A map's outcome per cell, one letter each, as its summary's `outcome_grid`.

    Attributes:
        legend: Letter -> outcome, and "." for a cell outside D(V).
        rows: How the rows and columns are laid out.
        cells: One text per row of joint axes[0], a letter per column.
    """

    legend: dict[str, str]
    rows: str
    cells: list[str]

    @classmethod
    def of(
        cls, grid: NDArray[np.int8], axes: tuple[int, int], outcomes: tuple[Outcome, ...]
    ) -> OutcomeGrid:
        """The outcome grid of a map's outcome indices into `OUTCOMES` per cell (n1, n2),
        -1 outside, its legend of the outcomes the map can have."""
        first, second = map(axis_name, axes)
        return cls(
            legend=legend(outcomes) | {".": "outside D(V)"},
            rows=f"{first} ascending (one row each); columns: {second} ascending",
            cells=["".join("." if v < 0 else LETTERS[OUTCOMES[v]] for v in row) for row in grid],
        )
