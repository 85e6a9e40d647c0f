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
do not move: h_t = 0 and c_i = w^T (d^2 h_i/dq^2) w) and the discs, fixed or moving
(`controller.obstacles.DiscAvoidance`, whose rows are `controller.cbf_discs`'s), in any
order and mixed. Any other function, a subclass of those included (it may change
`evaluate`, and c_i with it), is refused with a `ParameterError` in one line.

For an affine W_i = A_i . phi(p, q) + c, with phi_j = q_1 + ... + q_j and its rate
s_j = w_1 + ... + w_j,

    d^2 p[w, w]           = -sum_j l_j (cos phi_j, sin phi_j) s_j^2
    d^2 (cos phi_j)[w, w] = -cos phi_j s_j^2,   d^2 (sin phi_j)[w, w] = -sin phi_j s_j^2,

and the q_j and |q_j| features have none (|q_j| is smooth where W > 0 needs it). For
two links, s_1 = w1 and s_2 = w1 + w2.

Exponential CBF condition (Nguyen and Sreenath, 2016), linear in u, on h_i - H_FLOOR:

    a_i . u + c_i + k1 (a_i . w + h_t,i) + k0 (h_i - H_FLOOR) >= 0.

With k0, k1 > 0 and k1^2 >= 4 k0 the roots of s^2 + k1 s + k0 are real and negative,
so h_i >= H_FLOOR holds for all time from h_i(0) >= H_FLOOR, h_i'(0) + r (h_i(0) -
H_FLOOR) >= 0 (r the smaller root's magnitude) in continuous time, for a moving disc
too, as long as the QP is feasible: a disc that comes at the shoulder (where a = 0: no u
moves link 1's point nearest it) or that drives the arm into another barrier makes it
infeasible, which the filter reports, naming a disc's row by its function's name
("pillar_link2") like any other (below).

Torque limits, when the caller hands in the arm's dynamics: tau = M(q) u + b(q, w) with
|tau_j| <= tau_max_j, two rows each, linear in u. M and b come from the caller (MuJoCo,
in `sim`), so this module knows nothing of MuJoCo.

QP: min |u - u_nom|^2 subject to the rows, solved by DAQP (a dual active-set solver).
If it is infeasible with the torque rows, the torque rows are dropped and the QP solved
again (the motors then clip what they cannot give); `QpSolution.relaxed` says so. If it
is infeasible without them (barriers that contradict each other), u is u_nom and
`QpSolution.feasible` is False: never silent, the caller reports it. Either way
`QpSolution.conflict` names a smallest set of rows with no common u, barriers by name and
torque rows as "tau1 <= 500" or "tau2 >= -500". The rows are half-spaces of u in R^n, so
by Helly's theorem some n + 1 of them (or fewer) already contradict; the search tries
every set of one, two, then three rows (a few hundred small QPs, only at such a step),
which for two links finds a smallest set. For more links, where no set of three
contradicts, the deletion filter drops each row in turn that the rest still contradict
without: an irreducible set (at most n + 1 rows), not always a smallest one.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import daqp
import numpy as np

from controller.avoidance import (
    AffineAvoidance,
    AvoidanceFunction,
    affine_arrays,
    affine_values,
)
from controller.cbf_discs import disc_barriers
from controller.compiled import feature_count
from controller.kinematics import end_effector_jacobian, rows
from controller.law import Command, ControlOutput, TorqueBounds
from controller.obstacles import DiscAvoidance, disc_table, disc_values
from controller.params import (
    ArmGeometry,
    ParameterError,
    Target,
    require_per_joint,
    require_positive,
)
from controller.types import Array

# DAQP's exit flags: 1 optimal, 2 soft optimal, -1 infeasible; any other is a failure of
# the solver (cycling, iteration limit, ...), not a property of the QP.
_SOLVED, _INFEASIBLE = (1, 2), -1
# The rows keep h_i >= H_FLOOR rather than >= 0: the filter rides a barrier it may reach,
# and at h = 0 the solver's and the integrator's tolerances would put it a hair below,
# which the loops stop as a crossing (10 starts of Scenario 2's map did, before).
H_FLOOR = 1e-6  # [m, rad or m^2: h's unit]
TORQUE_INSIDE = 1e-4  # [N m]: a hundred times DAQP's primal tolerance (1e-6)
NO_BOUND = 1e30  # DAQP's "no upper bound" on a row


def hessian(n: int) -> Array:
    """The Hessian 2 I (n, n) of |u - u_nom|^2 over n joint accelerations."""
    return 2.0 * np.eye(n)


class QpError(RuntimeError):
    """DAQP stopped without an answer for a reason other than infeasibility."""


@dataclass(frozen=True)
class CbfGains:
    """Gains of the CBF law.

    Attributes:
        kp: Stiffness of the nominal attractor, one per joint [1/s^2 per m of task error].
        kd: Damping of the nominal attractor, one per joint [1/s].
        k0: Barrier gain on h [1/s^2].
        k1: Barrier gain on h' [1/s]; k1^2 >= 4 k0 (real, negative roots).
    """

    kp: tuple[float, ...]
    kd: tuple[float, ...]
    k0: float
    k1: float

    def __post_init__(self) -> None:
        require_per_joint("CBF gain kp", self.kp)
        require_per_joint("CBF gain kd", self.kd)
        if len(self.kp) != len(self.kd):
            raise ParameterError(
                f"CBF gains kp and kd need one value per joint each, got {len(self.kp)} "
                f"and {len(self.kd)}"
            )
        for name, value in (("k0", self.k0), ("k1", self.k1)):
            require_positive(f"CBF gain {name}", value)
        if self.k1**2 < 4 * self.k0:
            raise ParameterError(
                f"CBF gains need k1^2 >= 4 k0 (real roots), got k0 = {self.k0}, k1 = {self.k1}"
            )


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
        ht: dh_i/dt at fixed q (k,): zero but for moving discs.
        c: Curvatures c_i along (q + tau w, t + tau) (k,).
    """

    h: Array
    a: Array
    ht: Array
    c: Array


@dataclass(frozen=True)
class CbfFilter:
    """The CBF-QP law u(p, q, w, t) for affine and disc avoidance functions.

    Attributes:
        geometry: Link lengths.
        target: Planar target p*.
        gains: Nominal and barrier gains.
        barriers: The avoidance functions W_i used as h_i: `AffineAvoidance` and
            `DiscAvoidance` ones, in any order (module docstring).
    """

    geometry: ArmGeometry
    target: Target
    gains: CbfGains
    barriers: tuple[AvoidanceFunction, ...]
    _A: Array = field(init=False, repr=False, compare=False)
    _offset: Array = field(init=False, repr=False, compare=False)
    _D: Array = field(init=False, repr=False, compare=False)
    _lengths: Array = field(init=False, repr=False, compare=False)
    _order: Array = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = self.geometry.joints
        affine: list[AffineAvoidance] = []
        discs: list[DiscAvoidance] = []
        grouped: tuple[list[int], list[int]] = ([], [])
        for i, f in enumerate(self.barriers):
            # The exact classes: a subclass may change `evaluate`, and c_i with it.
            if type(f) is AffineAvoidance:
                if f.joints != n:
                    raise ParameterError(
                        f"barrier {f.name} is of an arm of {f.joints} joints, the arm has {n}"
                    )
                affine.append(f)
                grouped[0].append(i)
            elif type(f) is DiscAvoidance:
                if f.lengths != self.geometry.lengths:  # its rows use the filter's lengths
                    raise ParameterError(
                        f"barrier {f.name} is of an arm of links {f.lengths} m, the arm's "
                        f"are {self.geometry.lengths} m"
                    )
                discs.append(f)
                grouped[1].append(i)
            else:
                raise ParameterError(
                    f"the CBF law needs affine or disc avoidance functions (AffineAvoidance, "
                    f"DiscAvoidance); '{f.name}' is a {type(f).__name__}"
                )
        if len(self.gains.kp) != n:
            raise ParameterError(
                f"CBF gains kp, kd need one value per joint ({n}), got {len(self.gains.kp)}"
            )
        A, offset = affine_arrays(affine)
        object.__setattr__(self, "_A", A.reshape(-1, feature_count(n)))
        object.__setattr__(self, "_offset", offset)
        object.__setattr__(self, "_D", disc_table(discs))
        object.__setattr__(self, "_lengths", np.array(self.geometry.lengths, np.float64))
        # The terms are computed affine first, then discs; _order puts them back in order.
        object.__setattr__(self, "_order", np.argsort(np.array([*grouped[0], *grouped[1]])))

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the barriers, in order."""
        return tuple(f.name for f in self.barriers)

    @property
    def uses_dynamics(self) -> bool:
        """True: under a torque limit the QP takes the arm's M and b (torque rows)."""
        return True

    def compiled_table(self) -> None:
        """None: the QP runs in Python, so the physics loop takes its Python path."""
        return None

    def command(
        self, p: Array, q: Array, w: Array, torque: TorqueBounds | None, t: float = 0.0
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
        torque rows if given."""
        J = end_effector_jacobian(self.geometry, p, q)  # one Jacobian for both
        u_nom = self.nominal(p, q, w, J)
        h, a, ht, c = self.barrier_rows(p, q, w, t, J)
        k0, k1 = self.gains.k0, self.gains.k1
        G, g = a, -(c + k1 * (a @ w + ht) + k0 * (h - H_FLOOR))
        conflict: tuple[str, ...] = ()
        if torque is not None:
            # |M u + b| <= limit as -M u >= b - limit and M u >= -limit - b, aimed
            # TORQUE_INSIDE within the limit so that the solver's tolerance never makes
            # the motors clip its answer.
            limit = torque.limit - TORQUE_INSIDE
            G_all = np.vstack((G, -torque.M, torque.M))
            g_all = np.concatenate((g, torque.b - limit, -limit - torque.b))
            solved = solve_qp(u_nom, G_all, g_all)
            if solved is not None:
                return QpSolution(solved[0], u_nom, h, (G_all, g_all), solved[1], True, False)
            names = (
                *self.names,
                *(f"tau{j + 1} <= {t:g}" for j, t in enumerate(torque.limit)),
                *(f"tau{j + 1} >= {-t:g}" for j, t in enumerate(torque.limit)),
            )
            conflict = tuple(names[i] for i in _contradicting(u_nom, G_all, g_all))
        solved = solve_qp(u_nom, G, g)
        if solved is None:
            conflict = tuple(self.names[i] for i in _contradicting(u_nom, G, g))
            return QpSolution(u_nom, u_nom, h, (G, g), np.zeros(len(g)), False, False, conflict)
        relaxed = torque is not None
        return QpSolution(solved[0], u_nom, h, (G, g), solved[1], True, relaxed, conflict)

    def nominal(self, p: Array, q: Array, w: Array, J: Array | None = None) -> Array:
        """u_nom = -K_d w - K_p J^T (p - p*) [rad/s^2]; J = dp/dq if the caller has it."""
        J = end_effector_jacobian(self.geometry, p, q) if J is None else J
        e = p - np.array((self.target.x, self.target.y))
        return -np.array(self.gains.kd) * w - np.array(self.gains.kp) * (J.T @ e)

    def barrier_rows(
        self, p: Array, q: Array, w: Array, t: float = 0.0, J: Array | None = None
    ) -> BarrierTerms:
        """h, a = dh/dq, h_t and c of every barrier at one state (p (2,), q and w (n,))
        and time t [s] (module docstring); J = dp/dq if the caller has it."""
        parts = []
        if len(self._A) or not len(self._D):  # (also the empty terms of no barrier)
            parts.append(self._affine_rows(p, q, w, J))
        if len(self._D):
            parts.append(BarrierTerms(*disc_barriers(self._D, self._lengths, q, w, t)))
        if len(parts) == 1:  # one family, in order already
            return parts[0]
        stacked = (np.concatenate(terms)[self._order] for terms in zip(*parts, strict=True))
        return BarrierTerms(*stacked)

    def barrier_terms(
        self, p: Array, q: Array, w: Array, J: Array | None = None, t: float = 0.0
    ) -> tuple[Array, Array, Array]:
        """h (k,), a = dh/dq (k, n) and c (k,) of `barrier_rows`."""
        h, a, _, c = self.barrier_rows(p, q, w, t, J)
        return h, a, c

    def _affine_rows(self, p: Array, q: Array, w: Array, J: Array | None) -> BarrierTerms:
        """The terms of the affine barriers (module docstring), h_t = 0."""
        A, n = self._A, self.geometry.joints
        value = affine_values(A, self._offset, p, q)
        J = end_effector_jacobian(self.geometry, p, q) if J is None else J
        a = value.grad_p @ J + value.grad_q
        pp = np.zeros(2)
        trig = 2 + 2 * n  # the column of cos phi_1
        curvature = np.zeros(len(A))
        phi = s = 0.0
        for j, length in enumerate(self.geometry.lengths):
            phi, s = (q[0], w[0]) if j == 0 else (phi + q[j], s + w[j])
            u_j = np.array((math.cos(phi), math.sin(phi)))
            pp = -(length * u_j * s**2) if j == 0 else pp - length * u_j * s**2
            if j < n - 1:  # the cos and sin features stop at link n - 1
                bend = (A[:, trig + 2 * j] * u_j[0] + A[:, trig + 2 * j + 1] * u_j[1]) * s**2
                curvature = bend if j == 0 else curvature + bend
        c = A[:, 0:2] @ pp - curvature
        return BarrierTerms(value.value, a, np.zeros(len(A)), c)

    def avoidance_values(self, p: Array, q: Array, t: float | Array = 0.0) -> Array:
        """h_i = W_i at the given states and times (..., k)."""
        shape = np.broadcast_shapes(p.shape[:-1], q.shape[:-1], np.shape(t))
        parts = []
        if len(self._A) or not len(self._D):
            value = affine_values(self._A, self._offset, p, q).value
            parts.append(np.broadcast_to(value, (*shape, len(self._A))))
        if len(self._D):
            parts.append(disc_values(self._D, self.geometry.lengths, q, t, shape)[0].value)
        if len(parts) == 1:
            return parts[0]
        return np.concatenate(parts, axis=-1)[..., self._order]

    def watch(self, p: Array, q: Array, w: Array, t: float = 0.0) -> ControlOutput:
        """V (the nominal energy, as `evaluate`) and the h_i at one state and time t, u
        and G NaN: no QP, since the loop takes u from `command`."""
        nan = np.full(self.geometry.joints, np.nan)
        W = self.avoidance_values(p, q, t)
        return ControlOutput(u=nan, G=nan, V=self.energy(p, w), W=W)

    def energy(self, p: Array, w: Array) -> Array:
        """The nominal attractor's energy 1/2 |p - p*|^2 + 1/2 |w|^2 at p (..., 2) and
        w (..., n)."""
        e = p - np.array((self.target.x, self.target.y))
        return 0.5 * np.sum(e**2, axis=-1) + 0.5 * np.sum(w**2, axis=-1)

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


def _contradicting(u_nom: Array, G: Array, g: Array) -> tuple[int, ...]:
    """A set of rows of G u >= g with no common u (module docstring): a smallest among
    sets of up to three (for two joints a smallest, by Helly's theorem in R^2), else an
    irreducible one by the deletion filter, or every row if rounding hides one."""
    for size in (1, 2, 3):
        for subset in itertools.combinations(range(len(g)), size):
            index = list(subset)
            if solve_qp(u_nom, G[index], g[index]) is None:
                return subset
    kept = list(range(len(g)))
    if solve_qp(u_nom, G, g) is None:
        for i in range(len(g)):
            rest = [j for j in kept if j != i]
            if solve_qp(u_nom, G[rest], g[rest]) is None:
                kept = rest
    return tuple(kept)


def solve_qp(u_nom: Array, G: Array, g: Array) -> tuple[Array, Array] | None:
    """argmin |u - u_nom|^2 s.t. G u >= g, and its multipliers; None if infeasible.

    Raises:
        QpError: DAQP failed for another reason (its exit flag says which).

    When u_nom satisfies every row it is the minimiser, returned as it is with no
    multiplier (no solver call: the filter is inactive). Otherwise DAQP solves
    min 1/2 x'Hx + f'x s.t. bl <= A x <= bu, here H = 2 I, f = -2 u_nom, bl = g, bu = inf.
    """
    if (G @ u_nom >= g).all():
        return u_nom.copy(), np.zeros(len(g))
    A = np.ascontiguousarray(G, dtype=np.float64)
    lower = np.ascontiguousarray(g, dtype=np.float64)
    upper, sense = np.full(len(g), NO_BOUND), np.zeros(len(g), dtype=np.int32)
    x, _, exitflag, info = daqp.solve(hessian(len(u_nom)), -2.0 * u_nom, A, upper, lower, sense)
    if exitflag == _INFEASIBLE:
        return None
    if exitflag not in _SOLVED:
        raise QpError(f"DAQP stopped with exit flag {exitflag} on a QP of {len(g)} rows")
    # DAQP's lambda is signed by which bound is active: the lower bound gives lambda < 0.
    return np.asarray(x, dtype=np.float64), np.maximum(-np.asarray(info["lam"]), 0.0)
