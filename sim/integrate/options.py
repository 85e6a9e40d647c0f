"""How a batch of kinematic runs is integrated and judged (`BatchOptions`).

One home for the options, below both the integrator (`sim.integrate.batch`) and the
outcomes it reports (`sim.integrate.batch_result`), which both read them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from sim.choices import Array
from sim.errors import OptionError
from sim.outcome import REACH_TOLERANCE, REST_ANGLE, REST_SPEED
from sim.value_checks import require_positive, require_whole

# Steps one trajectory may take before it counts as failed, accepted and rejected (the
# batched integrator's) or LSODA's (`sim.integrate.kinematic`): a law that drives the
# state so fast that the steps shrink without end would otherwise run for hours. The
# examples' 40 s runs take 760 to 3,600 LSODA steps, every law.
MAX_STEPS_PER_RUN = 200_000


@dataclass(frozen=True)
class BatchOptions:
    """How a batch is integrated and judged.

    Attributes:
        t_final: End time [s].
        rtol: Relative tolerance of the per-trajectory error control.
        atol: Absolute tolerance [units of each state].
        output_step: Step of the output grid on which the distance is sampled [s].
        reach_tolerance: Distance to the target that counts as reached [m].
        rest_speed: Joint rates below which a state can be at rest [rad/s].
        rest_angle: Newton step to the nearby minimum of the potential below which a slow
            state away from the target is trapped [rad].
        settle: Stop a run once V < V_settle at rest (see `sim.integrate.batch`).
        keep_trajectories: Also return every state on the output grid (memory n x grid).
        batch_size: Trajectories integrated per call of the compiled integrator, a
            progress report after each; with a user's avoidance functions, the most
            points each call of their NumPy code evaluates.
        h_max: Largest step [s].
        h_min: A step below this is a failure [s].
        max_steps: Most accepted and rejected steps of one trajectory (of a law run one
            start at a time, its LSODA steps: `sim.integrate.per_start`).

    Raises:
        OptionError: A field outside what is allowed.
    """

    t_final: float = 40.0
    rtol: float = 1e-5
    atol: float = 1e-7
    output_step: float = 0.05
    reach_tolerance: float = REACH_TOLERANCE
    rest_speed: float = REST_SPEED
    rest_angle: float = REST_ANGLE
    settle: bool = True
    keep_trajectories: bool = False
    batch_size: int = 2048
    h_max: float = 1.0
    h_min: float = 1e-12
    max_steps: int = MAX_STEPS_PER_RUN

    def __post_init__(self) -> None:
        positive = ("t_final", "rtol", "atol", "output_step", "reach_tolerance")
        for name in (*positive, "rest_speed", "rest_angle", "h_max", "h_min"):
            require_positive(name, getattr(self, name), OptionError)
        if self.output_step > self.t_final:
            raise OptionError(f"output_step {self.output_step} exceeds t_final {self.t_final}")
        for name in ("batch_size", "max_steps"):
            require_whole(name, getattr(self, name), 1, OptionError)

    def settings(self) -> Settings:
        """The options as the compiled integrator reads them."""
        return Settings(
            t_final=float(self.t_final),
            rtol=float(self.rtol),
            atol=float(self.atol),
            reach_tolerance=float(self.reach_tolerance),
            rest_speed=float(self.rest_speed),
            rest_angle=float(self.rest_angle),
            V_settle=float(self.V_settle),
            settle=bool(self.settle),
            h_max=float(self.h_max),
            h_min=float(self.h_min),
            max_steps=int(self.max_steps),
        )

    @property
    def V_settle(self) -> float:
        """V below which distance < reach_tolerance and |w| < rest_speed for ever."""
        return 0.5 * min(self.reach_tolerance, self.rest_speed) ** 2

    def grid(self) -> Array:
        """The output grid, 0 .. t_final in steps of about `output_step` [s]."""
        n = math.ceil(self.t_final / self.output_step - 1e-9)
        return np.linspace(0.0, self.t_final, n + 1)


class Settings(NamedTuple):
    """What the compiled integrator reads of `BatchOptions`, as numbers of fixed types
    (one compiled version whatever types the options were given in)."""

    t_final: float
    rtol: float
    atol: float
    reach_tolerance: float
    rest_speed: float
    rest_angle: float
    V_settle: float
    settle: bool
    h_max: float
    h_min: float
    max_steps: int
