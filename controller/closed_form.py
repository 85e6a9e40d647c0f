"""The paper's hand-derived G1, G2 (Scenario 1) and G3, G4 (Scenario 2), slips corrected.

Kept as an independent reference for the tests: written from the printed formulas, not
from `controller.laws.lyapunov`. State x = (x1, ..., x6) as in system (4); Scenario 1 has
beta = (beta1, beta2), Scenario 2 beta = (beta1, ..., beta10). The correction
(`docs/method.md`): G2's avoidance term is beta1/W1^2 - beta2/W2^2 (printed without the
squares).
"""

from __future__ import annotations

import math

import numpy as np

from controller.types import Array


def scenario1_G(
    x: Array, target: tuple[float, float], l2: float, beta: tuple[float, float]
) -> Array:
    """(G1, G2) of section 5.1.1 (..., 2), with G2's squares restored."""
    x1, x2, x3, x4 = x[..., 0], x[..., 1], x[..., 2], x[..., 3]
    p1, p2 = target
    W1 = np.abs(x4)
    W2 = math.pi - np.abs(x4)
    S = beta[0] / W1 + beta[1] / W2
    F = 0.5 * ((x1 - p1) ** 2 + (x2 - p2) ** 2)
    G1 = ((x2 - p2) * x1 - (x1 - p1) * x2) * (1 + S)
    G2 = l2 * ((x2 - p2) * np.cos(x3 + x4) - (x1 - p1) * np.sin(x3 + x4)) * (1 + S) - F * (
        x4 / np.abs(x4)
    ) * (beta[0] / W1**2 - beta[1] / W2**2)
    return np.stack((G1, G2), axis=-1)


def scenario2_W(x: Array, l1: float, a: float, b: float) -> Array:
    """W1..W10 of section 5.2 (..., 10)."""
    x1, x2, x3, x4 = x[..., 0], x[..., 1], x[..., 2], x[..., 3]
    return np.stack(
        (
            np.abs(x4),
            math.pi - np.abs(x4),
            x1,
            a - x1,
            x2,
            b - x2,
            x3,
            math.pi / 2 - x3,
            b - l1 * np.sin(x3),
            a - l1 * np.cos(x3),
        ),
        axis=-1,
    )


def scenario2_G(
    x: Array,
    target: tuple[float, float],
    l1: float,
    l2: float,
    a: float,
    b: float,
    beta: tuple[float, ...],
) -> Array:
    """(G3, G4) of section 5.2.4 (..., 2), as printed."""
    x1, x2, x3, x4 = x[..., 0], x[..., 1], x[..., 2], x[..., 3]
    p1, p2 = target
    W = scenario2_W(x, l1, a, b)
    B = np.asarray(beta)
    S = np.sum(B / W, axis=-1)
    r = B / W**2  # r[..., i - 1] = beta_i / W_i^2
    F = 0.5 * ((x1 - p1) ** 2 + (x2 - p2) ** 2)
    s12, c12 = np.sin(x3 + x4), np.cos(x3 + x4)
    G3 = ((x2 - p2) * x1 - (x1 - p1) * x2) * (1 + S) - F * (
        (-r[..., 2] + r[..., 3]) * x2
        + (r[..., 4] - r[..., 5]) * x1
        + r[..., 6]
        - r[..., 7]
        - r[..., 8] * l1 * np.cos(x3)
        + r[..., 9] * l1 * np.sin(x3)
    )
    G4 = l2 * ((x2 - p2) * c12 - (x1 - p1) * s12) * (1 + S) - F * (
        (r[..., 0] - r[..., 1]) * (x4 / np.abs(x4))
        + (-r[..., 2] + r[..., 3]) * l2 * s12
        + (r[..., 4] - r[..., 5]) * l2 * c12
    )
    return np.stack((G3, G4), axis=-1)
