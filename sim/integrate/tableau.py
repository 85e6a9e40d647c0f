"""The Butcher tableau of the batched integrator: Kennedy & Carpenter's ARK3(2)4L[2]SA.

An additive Runge-Kutta pair (Appl. Numer. Math. 44 (2003) 139-181): an explicit part,
a singly diagonally implicit part with the same weights b, and an embedding of order 2
for the error control. `sim.integrate.imex` takes a step of it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from sim.choices import Array


class Tableau(NamedTuple):
    """An additive Runge-Kutta pair: explicit part, diagonally implicit part, embedding.

    Over a step h from x_n at t_n, stage i at t_n + c_i h solves
    Z_i = x_n + h sum_{j<i} (AE_ij f_E(Z_j) + AI_ij f_I(Z_j)) + h AI_ii f_I(Z_i), and
    x_{n+1} = x_n + h sum_j b_j x'(Z_j) (`sim.integrate.imex` gives f_I). A named tuple
    of arrays and numbers, as the compiled step takes it.

    Attributes:
        AE: Explicit coefficients (s, s), strictly lower triangular.
        AI: Implicit coefficients (s, s), lower triangular, AI_00 = 0.
        b: Weights of the solution (s,), shared by both parts.
        b_hat: Weights of the embedded solution (s,).
        c: The stages' times, fractions of the step (s,): the rows' sums of AE and AI.
        embedded_order: Order of the embedding; the step size goes with its error.
    """

    AE: Array
    AI: Array
    b: Array
    b_hat: Array
    c: Array
    embedded_order: int

    @property
    def stages(self) -> int:
        """Number of stages s."""
        return len(self.b)


def _ark324() -> Tableau:
    g = 1767732205903 / 4055673282236  # gamma, the diagonal of the implicit part
    AE = np.zeros((4, 4))
    AE[1, 0] = 1767732205903 / 2027836641118
    AE[2, :2] = (5535828885825 / 10492691773637, 788022342437 / 10882634858940)
    AE[3, :3] = (
        6485989280629 / 16251701735622,
        -4246266847089 / 9704473918619,
        10755448449292 / 10357097424841,
    )
    b = np.array(
        (
            1471266399579 / 7840856788654,
            -4482444167858 / 7529755066697,
            11266239266428 / 11593286722821,
            g,
        )
    )
    AI = np.zeros((4, 4))
    AI[1, :2] = (g, g)
    AI[2, :3] = (2746238789719 / 10658868560708, -640167445237 / 6845629431997, g)
    AI[3, :] = b
    b_hat = np.array(
        (
            2756255671327 / 12835298489170,
            -10771552573575 / 22201958757719,
            9247589265047 / 10645013368117,
            2193209047091 / 5459859503100,
        )
    )
    return Tableau(AE, AI, b, b_hat, AE.sum(axis=1), embedded_order=2)


# The batch's pair, by the name the maps' headers record it under.
ARK324_NAME = "ark324"
ARK324 = _ark324()
