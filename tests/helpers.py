"""Objects several test modules build their cases from."""

from __future__ import annotations

import signal

import numpy as np

from controller import AvoidanceFunction, AvoidanceValue


class BlindRoof(AvoidanceFunction):
    """W = 5 - y with its gradient withheld: the controller cannot feel this roof.

    A valid avoidance function keeps the state inside D(V) in continuous time, so a run
    that leaves the domain needs one like this, whose repulsion the law does not see.
    """

    name = "blind_roof"
    description = "a roof at y = 5 whose repulsion the controller does not see"

    def evaluate(self, p: np.ndarray, q: np.ndarray) -> AvoidanceValue:
        value = (5.0 - p[..., 1])[..., None]
        zero = np.zeros((*p.shape[:-1], 1, 2))
        return AvoidanceValue(value, zero, zero)


def default_signals() -> None:
    """`preexec_fn` of a command a test signals: SIGINT, SIGTERM and SIGHUP at their
    defaults, as a user's shell leaves them, whatever the test runner inherited (a job
    started in the background of a non-interactive shell ignores SIGINT, and a command
    keeps a signal its parent ignored)."""
    for number in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(number, signal.SIG_DFL)
