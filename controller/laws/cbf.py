"""A control-barrier-function QP safety filter: the second control law.

Nominal control, an attractor with gains of its own (the paper's law with every
beta = 0 when K_d = alpha and K_p = 1):

    u_nom = -K_d w - K_p J(q)^T (p - p*)

Barriers: the avoidance functions W_i as h_i(q, t) = W_i(FK(q), q, t), of relative
degree two in the joint accelerations u (q'' = u):

    h_i'  = a_i . w + h_t,i,      a_i = J^T dW_i/dp + dW_i/dq,   h_t,i = dW_i/dt at fixed q
    h_i'' = a_i . u + c_i,        c_i = w^T (d^2 h_i/dq^2) w + 2 w . d(dh_i/dq)/dt
                                        + d^2 h_i/dt^2      (d/dt at fixed q),

c_i the curvature of h_i along (q + tau w, t + tau). The filter takes two families, each
with its c_i exact: the affine functions (`controller.avoidance.AffineAvoidance`, which
do not move: h_t = 0 and c_i = w^T (d^2 h_i/dq^2) w, `controller.laws.cbf_compiled`'s rows)
and the obstacles of every registered kind, fixed or moving
(`controller.obstacles.ObstacleAvoidance`, whose rows are their kinds'), in any order and
mixed. Any other function, a subclass of
those included (it may change `evaluate`, and c_i with it), is refused with a
`ParameterError` in one line.

Exponential CBF condition (Nguyen and Sreenath, 2016), linear in u, on h_i - H_FLOOR:

    a_i . u + c_i + k1 (a_i . w + h_t,i) + k0 (h_i - H_FLOOR) >= 0.

With k0, k1 > 0 and k1^2 >= 4 k0 the roots of s^2 + k1 s + k0 are real and negative,
so h_i >= H_FLOOR holds for all time from h_i(0) >= H_FLOOR, h_i'(0) + r (h_i(0) -
H_FLOOR) >= 0 (r the smaller root's magnitude) in continuous time, for a moving obstacle
too, as long as the QP is feasible: an obstacle that comes at the shoulder (where a = 0:
no u moves link 1's point nearest it) or that drives the arm into another barrier makes
it infeasible, which the filter reports, naming an obstacle's row by its function's name
("pillar_link2") like any other (below).

Torque limits, when the caller hands in the arm's dynamics: tau = M(q) u + b(q, w) with
|tau_j| <= tau_max_j, two rows each, linear in u. M and b come from the caller (MuJoCo,
in `sim`), so this module knows nothing of MuJoCo.

QP: min |u - u_nom|^2 subject to the rows, solved in compiled code, the rows too
(`controller.laws.cbf_compiled.cbf_one`, its solver `controller.laws.qp`'s dual active-set method).
If it is infeasible with the torque rows, the torque rows are dropped and the QP solved
again (the motors then clip what they cannot give); `QpSolution.relaxed` says so. If it
is infeasible without them (barriers that contradict each other), u is u_nom and
`QpSolution.feasible` is False: never silent, the caller reports it. Either way
`QpSolution.conflict` names a smallest set of rows with no common u
(`controller.laws.qp.contradicting_rows`), barriers by name and torque rows as "tau1 <= 500"
or "tau2 >= -500".
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import NamedTuple

import numpy as np

from controller.avoidance import AvoidanceFunction, affine_values
from controller.kernel import Kernel
from controller.kinematics import rows
from controller.laws.base import Command, ControlLaw, ControlOutput, TorqueBounds
from controller.laws.cbf_compiled import (
    FAILED,
    FALLBACK,
    RELAXED,
    SOLVED,
    barrier_terms_one,
    cbf_one,
    cbf_rows_one,
    cbf_watch_one,
)
from controller.laws.cbf_kernel import kernel as cbf_kernel
from controller.laws.cbf_table import CbfGains, CbfTable, cbf_table
from controller.laws.qp import QpError, contradicting_rows
from controller.obstacles import obstacle_values
from controller.params import (
    ArmGeometry,
    Target,
)
from controller.types import Array


@dataclass(frozen=True)
class QpSolution:
    """The filter's answer at one state.

    Attributes:
        u: Joint accelerations (n,) [rad/s^2].
        u_nom: The nominal control (n,) [rad/s^2].
        h: Barrier values (k,).
        rows: The constraint rows G u >= g as (G (m, n), g (m,)), barriers first.
        multipliers: Lagrange multipliers of the rows (m,), >= 0.
        feasible: Whether the QP had a solution (else u = u_nom).
        relaxed: Whether the torque rows were dropped to find one.
        conflict: A smallest set of rows that cannot all hold (module docstring), ()
            when the QP was solved with every row.
    """

    u: Array
    u_nom: Array
    h: Array
    rows: tuple[Array, Array]
    multipliers: Array
    feasible: bool
    relaxed: bool
    conflict: tuple[str, ...] = ()


class BarrierTerms(NamedTuple):
    """The barriers' terms at one state (module docstring), in the order of the barriers.

    Attributes:
        h: Values h_i (k,) [m, rad or m^2].
        a: dh_i/dq (k, n).
        ht: dh_i/dt at fixed q (k,): zero but for moving obstacles.
        c: Curvatures c_i along (q + tau w, t + tau) (k,).
    """

    h: Array
    a: Array
    ht: Array
    c: Array


@dataclass(frozen=True)
class CbfFilter(ControlLaw):
    """The CBF-QP law u(p, q, w, t) for affine and obstacle avoidance functions.

    Attributes:
        geometry: Link lengths.
        target: Planar target p*.
        gains: Nominal and barrier gains.
        barriers: The avoidance functions W_i used as h_i: `AffineAvoidance` and
            `ObstacleAvoidance` ones, in any order (module docstring).
        table: The law as arrays for compiled code (`controller.laws.cbf_compiled.cbf_one`).
    """

    geometry: ArmGeometry
    target: Target
    gains: CbfGains
    barriers: tuple[AvoidanceFunction, ...]
    table: CbfTable = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        table = cbf_table(self.geometry, self.target, self.gains, self.barriers)
        object.__setattr__(self, "table", table)

    def __reduce__(self) -> tuple[type[CbfFilter], tuple[object, ...]]:
        """The filter built again from its fields where it is unpickled: its table holds
        the obstacle kinds' compiled addresses of the process that built it
        (`controller.obstacles.kind.addresses`), which another process's are not."""
        return type(self), tuple(getattr(self, f.name) for f in fields(self) if f.init)

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the barriers, in order."""
        return tuple(f.name for f in self.barriers)

    @property
    def uses_dynamics(self) -> bool:
        """True: under a torque limit the QP takes the arm's M and b (torque rows)."""
        return True

    def compiled_table(self) -> CbfTable | None:
        """The law's arrays, which its kernel lays out (`controller.laws.cbf_kernel`); None for a
        subclass, which may change `solve` or `watch` and so runs on the loop's Python
        path."""
        return self.table if type(self) is CbfFilter else None

    def kernel(self) -> Kernel | None:
        """The law through the kernel door (`controller.laws.cbf_kernel`); None for a subclass,
        as `compiled_table`."""
        table = self.compiled_table()
        return None if table is None else cbf_kernel(table)

    def command(
        self, p: Array, q: Array, w: Array, torque: TorqueBounds | None = None, t: float = 0.0
    ) -> Command:
        """`solve` as a `Command`: the note says when the torque rows were dropped or the
        QP had no answer."""
        s = self.solve(p, q, w, torque, t)
        rows = ", ".join(s.conflict)
        if not s.feasible:
            return Command(s.u, f"infeasible: {rows} contradict, u = u_nom")
        if s.relaxed:
            return Command(s.u, f"relaxed: {rows} contradict, torque rows dropped")
        return Command(s.u)

    def solve(
        self, p: Array, q: Array, w: Array, torque: TorqueBounds | None = None, t: float = 0.0
    ) -> QpSolution:
        """The filtered control at one state (p (2,), q and w (n,)) and time t [s], with
        torque rows if given (`controller.laws.cbf_compiled.cbf_one`).

        Raises:
            QpError: The solver stalled (no answer), which no QP of the law has done.
        """
        n, k = self.geometry.joints, len(self.barriers)
        m = k if torque is None else k + 2 * n
        h, G, g, u_nom = np.empty(k), np.empty((m, n)), np.empty(m), np.empty(n)
        u, lam = np.empty(n), np.empty(m)
        status = cbf_one(self.table, p, q, w, float(t), *_dynamics(torque), h, G, g, u_nom, u, lam)
        if status == SOLVED:
            return QpSolution(u, u_nom, h, (G, g), lam, True, False)
        if status == FAILED:
            raise QpError(f"the QP solver stalled on a QP of {m} rows at t = {t:g} s")
        if status == RELAXED:
            conflict = self.contradicting(u_nom, G, g, torque)
        else:  # FALLBACK: the barrier rows alone contradict
            conflict = self.contradicting(u_nom, G[:k], g[:k], None)
        rows = (G[:k], g[:k])
        return QpSolution(
            u, u_nom, h, rows, lam[:k], status != FALLBACK, status == RELAXED, conflict
        )

    def qp_rows(
        self, p: Array, q: Array, w: Array, torque: TorqueBounds | None = None, t: float = 0.0
    ) -> tuple[Array, Array, Array, Array]:
        """The QP that `solve` solves at one state and time t [s]: u_nom (n,), h (k,) and
        the rows G (m, n), g (m,), barriers first, then the torque rows if given."""
        n, k = self.geometry.joints, len(self.barriers)
        m = k if torque is None else k + 2 * n
        h, G, g, u_nom = np.empty(k), np.empty((m, n)), np.empty(m), np.empty(n)
        cbf_rows_one(self.table, p, q, w, float(t), *_dynamics(torque), h, G, g, u_nom)
        return u_nom, h, G, g

    def contradicting(
        self, u_nom: Array, G: Array, g: Array, torque: TorqueBounds | None
    ) -> tuple[str, ...]:
        """Names of a smallest set of rows of an infeasible QP with no common u
        (`controller.laws.qp.contradicting_rows`): barriers, then torque rows if given."""
        names = self.names
        if torque is not None:
            names += tuple(f"tau{j + 1} <= {t:g}" for j, t in enumerate(torque.limit))
            names += tuple(f"tau{j + 1} >= {-t:g}" for j, t in enumerate(torque.limit))
        return tuple(names[i] for i in contradicting_rows(u_nom, G, g))

    def barrier_rows(self, p: Array, q: Array, w: Array, t: float = 0.0) -> BarrierTerms:
        """h, a = dh/dq, h_t and c of every barrier at one state (p (2,), q and w (n,))
        and time t [s] (module docstring)."""
        n, k = self.geometry.joints, len(self.barriers)
        h, a, ht, c = np.empty(k), np.empty((k, n)), np.empty(k), np.empty(k)
        trig, J = np.empty((n, 2)), np.empty((2, n))
        barrier_terms_one(self.table, p, q, w, float(t), trig, J, h, a, ht, c)
        return BarrierTerms(h, a, ht, c)

    def barrier_terms(
        self, p: Array, q: Array, w: Array, t: float = 0.0
    ) -> tuple[Array, Array, Array]:
        """h (k,), a = dh/dq (k, n) and c (k,) of `barrier_rows`."""
        h, a, _, c = self.barrier_rows(p, q, w, t)
        return h, a, c

    def avoidance_values(self, p: Array, q: Array, t: float | Array = 0.0) -> Array:
        """h_i = W_i at the given states and times (..., k)."""
        shape = np.broadcast_shapes(p.shape[:-1], q.shape[:-1], np.shape(t))
        parts = []
        if len(self.table.A) or not len(self.table.Ob):
            value = affine_values(self.table.A, self.table.offset, p, q).value
            parts.append(np.broadcast_to(value, (*shape, len(self.table.A))))
        if len(self.table.Ob):
            Ob, lengths = self.table.Ob, self.geometry.lengths
            parts.append(obstacle_values(Ob, lengths, q, t, shape)[0].value)
        if len(parts) == 1:
            return parts[0]
        return np.concatenate(parts, axis=-1)[..., self.table.order]

    def watch(self, p: Array, q: Array, w: Array, t: float = 0.0) -> ControlOutput:
        """V (the nominal energy, as `evaluate`) and the h_i at one state and time t (the
        compiled rows' h: what `avoidance_values` gives, computed by the same functions;
        `cbf_watch_one`, which the compiled loop calls too), u and G NaN: no QP, since
        a loop that evaluates the law in Python takes u from `command`."""
        n, k = self.geometry.joints, len(self.barriers)
        h, a, ht, c = np.empty(k), np.empty((k, n)), np.empty(k), np.empty(k)
        trig, J = np.empty((n, 2)), np.empty((2, n))
        V = cbf_watch_one(self.table, p, q, w, float(t), trig, J, h, a, ht, c)
        nan = np.full(n, np.nan)
        return ControlOutput(u=nan, G=nan, V=np.asarray(V), W=h)

    def energy(self, p: Array, w: Array) -> Array:
        """The nominal attractor's energy 1/2 |p - p*|^2 + 1/2 |w|^2 at p (..., 2) and
        w (..., n)."""
        e = p - self.table.gains[:2]  # p*; the methods, quicker than np.sum on one state
        return 0.5 * (e * e).sum(axis=-1) + 0.5 * (w * w).sum(axis=-1)

    def evaluate(self, p: Array, q: Array, w: Array, t: float | Array = 0.0) -> ControlOutput:
        """u at each state (p (..., 2), q and w (..., n)) and time t [s] (one, or one per
        state), without torque rows, as `LyapunovController.evaluate`.

        V is the nominal attractor's energy 1/2 |p - p*|^2 + 1/2 |w|^2 (a measure of
        progress, not a Lyapunov function of the filtered loop); G = -(u + K_d w).
        """
        shape = np.broadcast_shapes(p.shape[:-1], q.shape[:-1], w.shape[:-1], np.shape(t))
        n = self.geometry.joints
        P, Q, Wd = rows(p, shape, 2), rows(q, shape, n), rows(w, shape, n)
        T = np.broadcast_to(np.asarray(t, np.float64), shape).reshape(-1)
        u, h = np.empty((len(P), n)), np.empty((len(P), len(self.barriers)))
        for i in range(len(P)):
            solution = self.solve(P[i], Q[i], Wd[i], None, float(T[i]))
            u[i], h[i] = solution.u, solution.h
        V = self.energy(P, Wd)
        G = -(u + np.array(self.gains.kd) * Wd)
        k = len(self.barriers)
        return ControlOutput(
            u=u.reshape(*shape, n),
            G=G.reshape(*shape, n),
            V=V.reshape(shape),
            W=h.reshape(*shape, k),
        )


def _dynamics(torque: TorqueBounds | None) -> tuple[Array, Array, Array]:
    """M, b and the limits as the compiled law takes them: empty for no torque rows (it
    reads M and b only with limits)."""
    if torque is None:
        return np.empty((0, 0)), np.empty(0), np.empty(0)
    return torque.M, torque.b, torque.limit
