"""What the simulations need of a control law: the interface both laws implement.

A law maps states (p, q, w) to joint accelerations u and reports the avoidance values it
watches (the W_i, or the barriers h_i), which the loops use to stop a run that crosses
one. `LyapunovController` (the paper's law) and `CbfFilter` (the CBF-QP safety filter)
are the two.
"""

from __future__ import annotations

from typing import Protocol

from controller.lyapunov import ControlOutput
from controller.params import ArmGeometry
from controller.types import Array


class ControlLaw(Protocol):
    """u(p, q, w) and the avoidance values it keeps positive."""

    @property
    def geometry(self) -> ArmGeometry:
        """Link lengths the law computes with."""
        ...

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the avoidance values in `ControlOutput.W`, in order."""
        ...

    def avoidance_values(self, p: Array, q: Array) -> Array:
        """The avoidance values at p, q (..., 2) each (..., k)."""
        ...

    def evaluate(self, p: Array, q: Array, w: Array) -> ControlOutput:
        """u, G, V and W at states p, q, w (..., 2) each."""
        ...

    def affine_table(self) -> tuple[Array, Array, Array, Array] | None:
        """The law as arrays for the compiled loop, or None for the Python loop."""
        ...
