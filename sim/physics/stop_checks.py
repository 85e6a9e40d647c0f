"""Why a dynamic run cannot go on at a step: a barrier crossed in discrete time, a
non-finite state, or a MuJoCo warning."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from sim.choices import Array
from sim.stop import Stop


def why_stop(
    names: tuple[str, ...], W: Array, V: float, data: mujoco.MjData, warnings: bool
) -> Stop | None:
    """Why the run cannot go on at this step, or None (the common case, checked cheaply).

    A non-finite state makes W or V non-finite, so the comparisons below catch it too.

    Args:
        names: The avoidance functions, in the order of W.
        W: Their values at the true state.
        V: The Lyapunov function there.
        data: The plant's data at this step (time, warning counters).
        warnings: Whether to read MuJoCo's warning counters (at the sample steps: they
            only grow, so none is missed).
    """
    now = float(data.time)
    if bool(np.all(W > 0)) and math.isfinite(V):
        if not warnings or not data.warning.number.any():
            return None
        warned = mujoco.mjtWarning(int(np.flatnonzero(data.warning.number)[0])).name
        return Stop(
            kind="warning", time=now, message=f"MuJoCo warning {warned} at t = {now:.4f} s"
        )
    if not math.isfinite(V) or bool(np.isnan(W).any()):
        return Stop(
            kind="nonfinite", time=now, message=f"state became non-finite at t = {now:.4f} s"
        )
    i = int(np.argmin(W))
    name = names[i]
    return Stop(
        kind="crossed",
        time=now,
        function=name,
        message=f"W {name} = {W[i]:.3g} <= 0 at t = {now:.4f} s: "
        "the discrete-time state crossed a barrier and left D(V)",
    )
