"""System (4)'s right-hand side over a batch of states, with the W, V and G it yields.

The batched counterpart of `sim.integrate.kinematic.closed_loop_rhs`: states
(r, 2 + 2 n), x = (p, q, w) of an arm of n joints, under u = -alpha w - G, with p' = J w.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from controller import LyapunovController, end_effector_jacobian
from sim.common import Array
from sim.integrate.kinematic import split_state


class Eval(NamedTuple):
    """The closed loop at a batch of states.

    Attributes:
        xdot: x' (r, 2 + 2 n) [m/s, rad/s, rad/s^2].
        W: Avoidance function values (r, k), in the controller's term order.
        V: Lyapunov function (r,).
        G: The gradient term (r, n), u = -alpha w - G [rad/s^2].
    """

    xdot: Array
    W: Array
    V: Array
    G: Array


def evaluate(controller: LyapunovController, x: Array) -> Eval:
    """x' of system (4), as `kinematic.closed_loop_rhs`, with the W, V and G it yields.

    Beyond a wall (some W_i <= 0) the barrier terms are undefined: the values there are
    NaN or infinite, without a warning, for the caller to test.
    """
    p, q, w = split_state(x)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        out = controller.evaluate(p, q, w)
        J = end_effector_jacobian(controller.geometry, p, q)
        p_dot = (J * w[:, None, :]).sum(axis=-1)
    return Eval(np.concatenate((p_dot, w, out.u), axis=1), out.W, out.V, out.G)


def min_W(W: Array) -> Array:
    """Smallest W per trajectory (r,) of W (r, k); +inf when there are no avoidance functions."""
    return W.min(axis=1) if W.shape[1] else np.full(W.shape[0], np.inf)
