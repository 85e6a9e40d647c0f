"""A map's plan: what a grid map runs, derived once from the scenario and the options.

The command line builds it (`map_plan`), and the kinematic map (`sim.studies.sweep.roa`),
the physics map (`sim.studies.sweep.physics`) and their summaries and figures receive it,
so that none of them derives the grid or the cells inside D(V) again (a chunk of runs on
a worker rebuilds the integrator's options from the map's options it carries).
"""

from __future__ import annotations

from dataclasses import dataclass

from sim.choices import Array, BoolArray
from sim.integrate.options import BatchOptions
from sim.scenario import Scenario
from sim.studies.sweep.domain import grid_axes, grid_configurations, in_domain
from sim.studies.sweep.options import SweepOptions


@dataclass(frozen=True)
class MapPlan:
    """The cells of a map and how each run from them is integrated and judged.

    Attributes:
        scenario: What runs (its variant decides the domain and the law).
        options: The map's options (grid, axes, end time, tolerances).
        batch: The kinematic integrator's options for this scenario (`t_final` is every
            run's end, kinematic or on MuJoCo) [s].
        first: Grid axis of joint options.axes[0] (n1,), cell centres [rad].
        second: Grid axis of joint options.axes[1] (n2,) [rad].
        inside: Which cells are inside D(V) (n1, n2).
        starts: The inside cells' configurations (m, n), row-major (first, second), every
            joint off the plane at the scenario's start [rad].
    """

    scenario: Scenario
    options: SweepOptions
    batch: BatchOptions
    first: Array
    second: Array
    inside: BoolArray
    starts: Array

    @property
    def axes(self) -> tuple[int, int]:
        """The two joints the map varies (0-based): rows, then columns."""
        return self.options.axes

    @property
    def runs(self) -> int:
        """How many cells are inside, one run each."""
        return len(self.starts)


def map_plan(scenario: Scenario, options: SweepOptions) -> MapPlan:
    """The plan of the map of `scenario` that `options` describe: its grid over the
    plane of `options.axes`, the cells inside D(V) of the scenario's variant, and the
    integrator's options."""
    first, second = grid_axes(scenario, options.grid, options.axes)
    q = grid_configurations(scenario, first, second, options.axes)
    inside = in_domain(scenario, scenario.controller(), q)
    return MapPlan(
        scenario=scenario,
        options=options,
        batch=options.batch_options(scenario),
        first=first,
        second=second,
        inside=inside.reshape(len(first), len(second)),
        starts=q[inside],
    )
