"""LSODA with a budget of steps, for the kinematic runs (`sim.integrate.kinematic`)."""

from __future__ import annotations

from typing import Any

from scipy.integrate import LSODA

from sim.integrate.options import MAX_STEPS_PER_RUN


class BudgetedLSODA(LSODA):
    """LSODA that fails its step once it has taken `max_steps` (SciPy's door for a user's
    `OdeSolver`: `solve_ivp` reports the failure, with the samples until then)."""

    def __init__(self, *args: Any, max_steps: int = MAX_STEPS_PER_RUN, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.max_steps, self.steps = max_steps, 0

    def _step_impl(self) -> tuple[bool, str | None]:
        if self.steps >= self.max_steps:
            return False, f"it took {self.max_steps} steps, its budget"
        self.steps += 1
        return super()._step_impl()
