"""The Lyapunov function V, its gradient term G and the acceleration control u.

With e = p - p*, F = 1/2 |e|^2 and S = sum_i beta_i / W_i,

    V     = F (1 + S) + 1/2 |w|^2
    dV/dp = e (1 + S) - F sum_i beta_i / W_i^2 dW_i/dp
    dV/dq =           - F sum_i beta_i / W_i^2 dW_i/dq
    G     = J(p, q)^T dV/dp + dV/dq
    u     = -alpha * w - G

Along system (4), p' = J w and q' = w, so dV/dt = w . (G + u) = -sum_k alpha_k w_k^2,
for an arm of any number n of joints (q, w and u have n components).
(The paper prints V0 without the 1/2 on |w|^2; its derivative needs it: `docs/method.md`.)

The formulas are written once, in `controller.compiled` (numba); this class holds the
parameters and hands batches of states to it. Avoidance functions that are not
`AffineAvoidance` (a user's subclass) are evaluated by their own NumPy code first.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

from controller.avoidance import (
    AffineAvoidance,
    AvoidanceFunction,
    AvoidanceValue,
    GroupEvaluator,
    affine_arrays,
    evaluate_groups,
    grouped,
)
from controller.compiled import feature_count
from controller.kernel import Kernel
from controller.kinematics import rows
from controller.laws.base import ControlLaw, ControlOutput, LawTable
from controller.laws.lyapunov_compiled import PARALLEL_FROM, law_rows, law_rows_parallel
from controller.laws.lyapunov_kernel import kernel as paper_kernel
from controller.obstacles import OBSTACLE_COLUMNS, CompiledFamilies, ObstacleAvoidance, addresses
from controller.params import ArmGeometry, Gains, ParameterError, Target, require_positive
from controller.types import Array, IndexArray


@dataclass(frozen=True)
class AvoidanceTerm:
    """One term beta / W of the Lyapunov function.

    Attributes:
        function: The avoidance function W.
        beta: Its control parameter beta > 0; larger repels more.
    """

    function: AvoidanceFunction
    beta: float

    def __post_init__(self) -> None:
        require_positive(f"beta of {self.function.name}", self.beta)


@dataclass(frozen=True)
class LyapunovController(ControlLaw):
    """The acceleration controller u(p, q, w) of the paper, for any avoidance terms.

    Attributes:
        geometry: Link lengths.
        target: Planar target p*.
        gains: Convergence parameters alpha.
        terms: Avoidance terms beta_i / W_i.
    """

    geometry: ArmGeometry
    target: Target
    gains: Gains
    terms: tuple[AvoidanceTerm, ...]
    _groups: tuple[GroupEvaluator, ...] = field(init=False, repr=False, compare=False)
    _order: IndexArray | None = field(init=False, repr=False, compare=False)
    _beta: Array = field(init=False, repr=False, compare=False)
    _alpha: Array = field(init=False, repr=False, compare=False)
    _target: Array = field(init=False, repr=False, compare=False)
    _gains: Array = field(init=False, repr=False, compare=False)
    _table: LawTable | None = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        names = [t.function.name for t in self.terms]
        if len(set(names)) != len(names):
            raise ParameterError(f"avoidance function names must be unique, got {names}")
        n = self.geometry.joints
        if len(self.gains.alpha) != n:
            raise ParameterError(
                f"alpha must have one value per joint ({n}), got {len(self.gains.alpha)}"
            )
        for term in self.terms:
            f = term.function
            if isinstance(f, AffineAvoidance | ObstacleAvoidance) and f.joints != n:
                raise ParameterError(
                    f"avoidance function {f.name} is of an arm of {f.joints} joints, the "
                    f"arm has {n}"
                )
        groups, order = grouped([term.function for term in self.terms])
        object.__setattr__(self, "_groups", groups)
        object.__setattr__(self, "_order", order)
        object.__setattr__(self, "_beta", np.array([t.beta for t in self.terms], dtype=np.float64))
        object.__setattr__(self, "_alpha", np.array(self.gains.alpha))
        object.__setattr__(self, "_target", np.array((self.target.x, self.target.y)))
        object.__setattr__(
            self,
            "_gains",
            np.array((*self._target, *self._alpha, *self.geometry.lengths), dtype=np.float64),
        )
        object.__setattr__(self, "_table", self._compiled_table())

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the avoidance functions, in term order."""
        return tuple(t.function.name for t in self.terms)

    def compiled_table(self) -> LawTable | None:
        """The law as arrays for compiled code, when it can be compiled: every avoidance
        function an `AffineAvoidance` or an `ObstacleAvoidance`, the affine ones first (as
        `Scenario.controller` orders them); None otherwise (a user's subclass, which only
        the NumPy path evaluates)."""
        return self._table

    def kernel(self) -> Kernel | None:
        """The law through the kernel door (`controller.laws.lyapunov_kernel`), when its table
        can be compiled; None otherwise."""
        return None if self._table is None else paper_kernel(self._table)

    def _compiled_table(self) -> LawTable | None:
        families = CompiledFamilies.of([t.function for t in self.terms])
        if not families.in_row_order:
            return None
        A, c = affine_arrays(list(families.affine))
        A = A.reshape(-1, feature_count(self.geometry.joints))
        return LawTable(A, c, families.table, self._beta, self._gains)

    def avoidance(self, p: Array, q: Array, t: float | Array = 0.0) -> AvoidanceValue:
        """W_i and their gradients at the given states and times, in term order (..., k)."""
        return evaluate_groups(self._groups, self._order, p, q, t)

    def avoidance_values(self, p: Array, q: Array, t: float | Array = 0.0) -> Array:
        """W_i at the given states and times (..., k)."""
        return self.avoidance(p, q, t).value

    def evaluate(self, p: Array, q: Array, w: Array, t: float | Array = 0.0) -> ControlOutput:
        """u, G, V and the W_i at end-effector positions p, joint angles q and rates w.

        Only meaningful inside D(V), where every W_i > 0; the caller checks `W`.

        Args:
            p: End-effector position (..., 2) [m].
            q: Joint angles (..., n) [rad].
            w: Joint rates (..., n) [rad/s].
            t: Time [s], one or one per state: where moving obstacles are.

        Returns:
            The control and the quantities it was computed from.
        """
        # broadcast_shapes costs more than the law on one state: only where shapes differ
        shape = p.shape[:-1]
        if not p.shape[:-1] == q.shape[:-1] == w.shape[:-1] or np.ndim(t):
            shape = np.broadcast_shapes(shape, q.shape[:-1], w.shape[:-1], np.shape(t))
        n = self.geometry.joints
        P, Q, Wd = rows(p, shape, 2), rows(q, shape, n), rows(w, shape, n)
        r, k = P.shape[0], len(self.terms)
        if np.ndim(t):
            T = np.ascontiguousarray(np.broadcast_to(np.asarray(t, np.float64), shape))
            T = T.reshape(-1)
        else:
            T = np.full(r, float(t))
        W, GP, GQ = np.empty((r, k)), np.empty((r, k, 2)), np.empty((r, k, n))
        table = self._table
        if table is None:  # a user's avoidance function: evaluated by NumPy, then the law
            av = self.avoidance(P, Q, T)
            W[:], GP[:], GQ[:] = av.value, av.grad_p, av.grad_q
            A, c = np.zeros((0, feature_count(n))), np.zeros(0)
            Ob = np.zeros((0, OBSTACLE_COLUMNS))
        else:
            A, c, Ob = table.A, table.c, table.Ob
        out, V = np.empty((r, 2 * n)), np.empty(r)
        compiled = table is not None
        gains, beta, kinds = self._gains, self._beta, addresses(Ob)
        args = (P, Q, Wd, T, gains, beta, A, c, Ob, kinds, compiled, W, GP, GQ, out, V)
        if r >= PARALLEL_FROM:
            law_rows_parallel(*args, numba.get_num_threads())
        else:
            law_rows(*args)
        return ControlOutput(
            u=out[:, :n].reshape(*shape, n),
            G=out[:, n:].reshape(*shape, n),
            V=V.reshape(shape),
            W=W.reshape(*shape, k),
        )
