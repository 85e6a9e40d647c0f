"""The curvature of the potential along the motion, H = dG/dq as system (4) sees it, at
one state, compiled.

G is the gradient of the potential F (1 + S) in the joint angles, with p moving with q
(p' = J w), so H = dG/dp J + dG/dq is the potential's Hessian in the joint angles:
positive definite at a local minimum, indefinite at a saddle. Two uses: the integrator
takes its stiff part implicitly (`stiffness`, `sim.integrate.imex`), and the judge of
end states tells a minimum from a saddle (`sim.integrate.judge`).
"""

from __future__ import annotations

import numpy as np

from sim.choices import Array
from sim.integrate.avoidance_tape import Tape
from sim.integrate.closed_loop import Law, Scratch, closed_loop
from sim.integrate.jit import inlined
from sim.integrate.linalg import symmetric_eigen

# Forward-difference step for H [rad]: about sqrt(machine epsilon) of angles of order 1.
FD_STEP = 1e-7


@inlined
def curvature(
    law: Law,
    tape: Tape,
    row: int,
    s: Scratch,
    x: Array,
    t: float,
    G0: Array,
    J: Array,
    H: Array,
    point: Array,
    xdot: Array,
) -> bool:
    """H = dG/dp J + dG/dq at state x and time t by forward differences, symmetrised:
    column k is (G(p + J_k h, q + h e_k) - G0) / h, h = `FD_STEP`, at w = 0 (G does not
    depend on w); NaN or inf where a point lies beyond a wall.

    Args:
        law: The law.
        tape: The tape of a user's avoidance functions (`closed_loop`).
        row: This trajectory's row of it.
        s: Work space of the evaluations.
        x: The state (2 + 2n,).
        t: Its time [s].
        G0: G at x (n,) [rad/s^2].
        J: J(p, q) at x (2, n) [m/rad].
        H: Out: H (n, n) [rad/s^2 per rad].
        point: Work space (2 + 2n,).
        xdot: Work space (2 + 2n,).

    Returns:
        False when an evaluation's avoidance values are asked for.
    """
    n = G0.shape[0]
    G = s.out[n:]  # where each evaluation leaves G (read once: a read costs a reference)
    point[2 + n :] = 0.0
    for k in range(n):
        point[0] = x[0] + J[0, k] * FD_STEP
        point[1] = x[1] + J[1, k] * FD_STEP
        for m in range(n):
            point[2 + m] = x[2 + m] + FD_STEP if m == k else x[2 + m]
        if not closed_loop(law, tape, row, s, point, t, xdot):
            return False
        for m in range(n):
            H[m, k] = (G[m] - G0[m]) / FD_STEP
    for a in range(n):
        for b in range(a + 1, n):
            H[a, b] = H[b, a] = 0.5 * (H[a, b] + H[b, a])
    return True


@inlined
def stiffness(H: Array, lam: Array, vectors: Array) -> None:
    """H with its negative curvature dropped, in place: sum_i max(lambda_i, 0) v_i v_i^T
    over its eigenpairs, 0 where unknown (a saddle's unstable direction is not stiff and
    is better taken explicitly).

    Args:
        H: The curvature (n, n); out: its stiffness.
        lam: Work space (n,).
        vectors: Work space (n, n).
    """
    n = H.shape[0]
    symmetric_eigen(H, lam, vectors)
    for a in range(n):
        for b in range(n):
            total = _positive(lam[0]) * vectors[a, 0] * vectors[b, 0]
            for i in range(1, n):
                total += _positive(lam[i]) * vectors[a, i] * vectors[b, i]
            H[a, b] = total if np.isfinite(total) else 0.0


@inlined
def _positive(value: float) -> float:
    """max(value, 0), NaN kept (as np.maximum: an unknown eigenvalue leaves H unknown)."""
    return 0.0 if value < 0.0 else value
