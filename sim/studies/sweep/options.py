"""What a sweep covers and how its runs are integrated: `SweepOptions`, checked when made."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from sim.errors import OptionError
from sim.integrate.options import BatchOptions
from sim.limits import MAX_GRID, MAX_RUNS, MAX_T_FINAL, MIN_RTOL
from sim.outcome import REACH_TOLERANCE
from sim.scenario import Scenario
from sim.studies.sweep.domain import DEFAULT_AXES, axis_name
from sim.value_checks import require_at_most, require_positive, require_whole

# Called with the number of runs just finished (a progress bar's `update`).
Progress = Callable[[int], object]

MAX_DECADES = 6.0  # beyond 10^6 times a parameter the sweep measures only overflow


@dataclass(frozen=True)
class SweepOptions:
    """What a sweep covers and how it is integrated.

    Attributes:
        grid: Cells per axis of the map.
        axes: The map's plane: the two joints it varies (0-based), the others at the
            scenario's start; (0, 1) is (theta1, theta2).
        t_final: End of every run [s]; the scenario's when None.
        tolerance: Distance to the target that counts as reached [m].
        rtol: Relative tolerance of the batched integrator (atol = rtol / 100).
        values: Values per swept parameter.
        decades: The sweep spans nominal x 10^[-decades, +decades].
        samples: Random initial configurations at rest in each parameter sweep.
        seed: Seed of that random sample.
        params: Parameters to sweep ("alpha1", "alpha2" or an avoidance function name
            for its beta); all when empty.

    Raises:
        OptionError: A field outside what is allowed.
    """

    grid: int = 100
    axes: tuple[int, int] = DEFAULT_AXES
    t_final: float | None = None
    tolerance: float = REACH_TOLERANCE
    rtol: float = 1e-5
    values: int = 9
    decades: float = 1.0
    samples: int = 16
    seed: int = 0
    params: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in ("grid", "values"):
            require_whole(name, getattr(self, name), 1, OptionError)
        require_whole("samples", self.samples, 0, OptionError)
        require_whole("seed", self.seed, 0, OptionError)
        for name in ("tolerance", "rtol", "decades"):
            require_positive(name, getattr(self, name), OptionError)
        if self.t_final is not None:
            require_positive("t_final", self.t_final, OptionError)
            require_at_most("t_final", self.t_final, MAX_T_FINAL, "s")
        require_at_most("grid", self.grid, MAX_GRID, "cells per axis")
        names = ",".join(map(axis_name, self.axes))
        if len(self.axes) != 2 or min(self.axes) < 0:
            raise OptionError(f"axes {names}: expected two joints theta_i,theta_j, i, j >= 1")
        if self.axes[0] == self.axes[1]:
            raise OptionError(f"axes {names}: the same joint twice; allowed: two joints")
        require_at_most(
            "values x (samples + 1)",
            self.values * (self.samples + 1),
            MAX_RUNS,
            "runs a parameter",
        )
        if not self.rtol >= MIN_RTOL:
            raise OptionError(f"rtol = {self.rtol:g} is tighter than the {MIN_RTOL:g} allowed")
        if self.decades > MAX_DECADES:
            raise OptionError(f"decades must be at most {MAX_DECADES}, got {self.decades!r}")

    def batch_options(self, scenario: Scenario) -> BatchOptions:
        """Integrator options for runs of `scenario`."""
        t_final = scenario.t_final if self.t_final is None else self.t_final
        return BatchOptions(
            t_final=t_final,
            rtol=self.rtol,
            atol=self.rtol / 100,
            output_step=min(0.05, t_final),
            reach_tolerance=self.tolerance,
        )
