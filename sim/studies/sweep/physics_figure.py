"""The figure of a physics map: the kinematic map, the physics map of the same grid and
the cells where the two verdicts differ, side by side."""

from __future__ import annotations

from typing import Any

import numpy as np

from sim.outcome import OUTCOMES
from sim.studies.sweep.figures import OUTCOME_COLOURS, outcome_panel, plane_extent, plane_panel
from sim.studies.sweep.physics import PhysicsMap
from sim.studies.sweep.roa import RoaMap

AGREE, KINEMATIC_ONLY, PHYSICS_ONLY, NEITHER = range(4)
VERDICT_COLOURS = ("#cfe8cf", "crimson", "tab:blue", "0.6")
VERDICTS = (
    "both reached",
    "reached kinematically, not on MuJoCo",
    "reached on MuJoCo only",
    "reached by neither",
)


def physics_figure(kinematic: RoaMap, physics: PhysicsMap) -> Any:
    """Three panels over the map's plane: kinematic outcome, physics outcome, verdicts."""
    import matplotlib.pyplot as plt

    plan = physics.plan
    s = plan.scenario
    fig, axes = plt.subplots(1, 3, figsize=(17, 5.6), layout="constrained")
    extent = plane_extent(plan.first, plan.second)
    k_grid, p_grid = kinematic.outcome_grid(), physics.outcome_grid()
    k_counts, p_counts = kinematic.result.counts(), physics.counts()
    reached_k = k_grid == OUTCOMES.index("reached")
    reached_p = p_grid == OUTCOMES.index("reached")
    verdict = np.select(
        [reached_k & reached_p, reached_k & ~reached_p, ~reached_k & reached_p],
        [AGREE, KINEMATIC_ONLY, PHYSICS_ONLY],
        NEITHER,
    ).astype(float)
    verdict[~plan.inside] = -1
    v_counts = [int(np.sum(verdict == v)) for v in range(4)]
    panels = (
        (k_grid, OUTCOME_COLOURS, OUTCOMES, k_counts, "kinematic model (system (4))"),
        (p_grid, OUTCOME_COLOURS, OUTCOMES, p_counts, "MuJoCo: thick links, masses, dt = 1 ms"),
        (
            verdict,
            VERDICT_COLOURS,
            VERDICTS,
            dict(zip(VERDICTS, v_counts, strict=True)),
            "where the verdicts differ",
        ),
    )
    for ax, (grid, colours, names, counts, title) in zip(axes, panels, strict=True):
        outcome_panel(ax, grid, colours, names, counts, extent, 7)
        ax.set_title(f"{title}, t = 0..{plan.batch.t_final:g} s")
        plane_panel(ax, s, plan.axes)
    fig.suptitle(
        f"{s.name} ({s.variant} avoidance): the kinematic and the physical region of "
        f"attraction, {plan.runs} configurations at rest"
    )
    return fig
