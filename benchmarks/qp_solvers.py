"""The CBF law's QP posed to its own compiled solver and to three libraries, DAQP,
quadprog and proxsuite's dense PROXQP, on the same problems, timed side by side, answers
compared; and the law with its QP solved by DAQP through Python, the
reference its compiled QP is checked against.

The problems are the filter's own: at every sampled state of a MuJoCo run of the CBF law
(with torque rows under a torque limit: M and b from MuJoCo), the QP

    min |u - u_nom|^2  s.t.  G u >= g

where u_nom breaks a row, so that the solver has work to do (where it breaks none, the
law returns u_nom without a step of the solver). Each is called directly, at its default
tolerances, on the problem already in its own form (the clock times the call alone):

- compiled: `controller.laws.qp.qp_one`, from Python     (the law calls it in compiled code)
- DAQP:     min 1/2 u'Hu + f'u,  g <= G u <= inf      (H = 2 I, f = -2 u_nom)
- quadprog: min 1/2 u'Hu - a'u,  C' u >= g            (a = 2 u_nom, C = G')
- PROXQP:   min 1/2 u'Hu + f'u,  g <= G u <= inf      (dense backend)

and DAQP through Python (`solve_daqp`: the u_nom check, the arrays built from G and g, the
multipliers), to show what that Python code adds. DAQP, quadprog and proxsuite are
development dependencies: the law needs none of them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from controller import forward_kinematics
from controller.compiled import angles_one, ends_one
from controller.laws.base import TorqueBounds
from controller.laws.cbf import CbfFilter, QpSolution
from controller.laws.cbf_compiled import cbf_one
from controller.laws.cbf_table import CbfTable
from controller.laws.qp import QpError, qp_one
from sim.choices import Array
from sim.errors import OptionError
from sim.physics.inverse import InverseDynamics
from sim.physics.loop import DynamicOptions, prepare, simulate_dynamic
from sim.physics.stress import Stress
from sim.scenario import Scenario

# DAQP's exit flags: 1 optimal, 2 soft optimal, -1 infeasible; any other is a failure of
# the solver (cycling, iteration limit, ...), not a property of the QP.
DAQP_SOLVED, DAQP_INFEASIBLE = (1, 2), -1
NO_BOUND = 1e30  # DAQP's "no upper bound" on a row


def hessian(n: int) -> Array:
    """The Hessian 2 I (n, n) of |u - u_nom|^2 over n joint accelerations."""
    return 2.0 * np.eye(n)


def solve_daqp(u_nom: Array, G: Array, g: Array) -> tuple[Array, Array] | None:
    """DAQP on the problem of `controller.laws.qp.solve_qp`, through Python: the
    reference the benchmark and the tests compare the compiled solver with.

    Raises:
        QpError: DAQP failed for another reason than infeasibility (its exit flag says
            which).

    When u_nom satisfies every row it is the minimiser, returned as it is with no
    multiplier (no solver call). Otherwise DAQP solves min 1/2 x'Hx + f'x s.t. bl <= A x
    <= bu, here H = 2 I, f = -2 u_nom, bl = g, bu = inf.
    """
    import daqp  # a development dependency, as the other libraries compared

    if (G @ u_nom >= g).all():
        return u_nom.copy(), np.zeros(len(g))
    A = np.ascontiguousarray(G, dtype=np.float64)
    lower = np.ascontiguousarray(g, dtype=np.float64)
    upper, sense = np.full(len(g), NO_BOUND), np.zeros(len(g), dtype=np.int32)
    x, _, exitflag, info = daqp.solve(hessian(len(u_nom)), -2.0 * u_nom, A, upper, lower, sense)
    if exitflag == DAQP_INFEASIBLE:
        return None
    if exitflag not in DAQP_SOLVED:
        raise QpError(f"DAQP stopped with exit flag {exitflag} on a QP of {len(g)} rows")
    # DAQP's lambda is signed by which bound is active: the lower bound gives lambda < 0.
    return np.asarray(x, dtype=np.float64), np.maximum(-np.asarray(info["lam"]), 0.0)


@dataclass(frozen=True)
class FilterQp:
    """One QP of the filter: min |u - u_nom|^2 s.t. G u >= g.

    Attributes:
        u_nom: The nominal control (n,) [rad/s^2].
        G: Constraint rows (m, n), barriers first, then the torque rows.
        g: Right-hand sides (m,).
    """

    u_nom: Array
    G: Array
    g: Array


class DaqpFilter(CbfFilter):
    """The CBF law with its QP solved by a library: the same QP (`CbfFilter.qp_rows`)
    solved by DAQP through Python (`solve_daqp`), under the same rule for
    an infeasible QP (`controller.laws.cbf`); the tests' reference for whole runs (its
    `compiled_table` is None, as a subclass's: it runs on the loop's Python path)."""

    def solve(
        self, p: Array, q: Array, w: Array, torque: TorqueBounds | None = None, t: float = 0.0
    ) -> QpSolution:
        u_nom, h, G, g = self.qp_rows(p, q, w, torque, t)
        k = len(h)
        conflict: tuple[str, ...] = ()
        if torque is not None:
            solved = solve_daqp(u_nom, G, g)
            if solved is not None:
                return QpSolution(solved[0], u_nom, h, (G, g), solved[1], True, False)
            conflict = self.contradicting(u_nom, G, g, torque)
        rows = (G[:k], g[:k])
        solved = solve_daqp(u_nom, *rows)
        if solved is None:
            conflict = self.contradicting(u_nom, *rows, None)
            return QpSolution(u_nom, u_nom, h, rows, np.zeros(k), False, False, conflict)
        return QpSolution(solved[0], u_nom, h, rows, solved[1], True, torque is not None, conflict)


def daqp_filter(law: CbfFilter) -> DaqpFilter:
    """The reference `DaqpFilter` of a CBF law: its geometry, target, gains and barriers."""
    return DaqpFilter(law.geometry, law.target, law.gains, law.barriers)


def filter_qps(scenario: Scenario, t_final: float, torque_limit: float | None) -> list[FilterQp]:
    """The QPs the filter solves at the sampled states of a run, where u_nom breaks a row.

    Args:
        scenario: A scenario whose law is the CBF filter.
        t_final: Length of the run [s].
        torque_limit: Every motor's limit [N m], so that the QPs carry torque rows; None
            for a run without a limit and QPs of the barrier rows alone.
    """
    law = scenario.control_law()
    if not isinstance(law, CbfFilter):
        raise OptionError(f"the QP comparison needs the CBF law; '{scenario.law}' is not it")
    n = law.geometry.joints
    stress = Stress() if torque_limit is None else Stress(torque_limit=(torque_limit,) * n)
    options = DynamicOptions(dt=scenario.dt, stress=stress)
    tr = simulate_dynamic(scenario, law, t_final, options)
    model, _ = prepare(scenario, options)
    inverse = InverseDynamics(model)
    qps = []
    for t, q, w in zip(tr.t, tr.q, tr.w, strict=True):
        torque = None
        if torque_limit is not None:
            torque = TorqueBounds(*inverse.dynamics(q, w), np.full(n, torque_limit))
        s = law.solve(forward_kinematics(law.geometry, q), q, w, torque, float(t))
        G, g = s.rows
        if s.feasible and not s.relaxed and not np.all(G @ s.u_nom >= g):
            qps.append(FilterQp(s.u_nom, G, g))
    return qps


def _compiled_form(qp: FilterQp) -> tuple[Any, ...]:
    return (qp.u_nom, qp.G, qp.g, np.empty(len(qp.u_nom)), np.empty(len(qp.g)))


def _compiled_call(*form: Any) -> Array:
    qp_one(*form)
    return np.asarray(form[3])


def _daqp_form(qp: FilterQp) -> tuple[Any, ...]:
    m = len(qp.g)
    return (
        hessian(len(qp.u_nom)),
        -2.0 * qp.u_nom,
        qp.G.copy(),
        np.full(m, NO_BOUND),
        qp.g.copy(),
        np.zeros(m, np.int32),
    )


def _daqp_call(*form: Any) -> Array:
    import daqp  # a development dependency, as the other libraries compared

    return np.asarray(daqp.solve(*form)[0])


def _quadprog_form(qp: FilterQp) -> tuple[Any, ...]:
    return (hessian(len(qp.u_nom)), 2.0 * qp.u_nom, np.ascontiguousarray(qp.G.T), qp.g.copy(), 0)


def _quadprog_call(*form: Any) -> Array:
    import quadprog

    return np.asarray(quadprog.solve_qp(*form)[0])


def _proxqp_form(qp: FilterQp) -> tuple[Any, ...]:
    return (
        hessian(len(qp.u_nom)),
        -2.0 * qp.u_nom,
        None,
        None,
        qp.G.copy(),
        qp.g.copy(),
        np.full(len(qp.g), NO_BOUND),
    )


def _proxqp_call(*form: Any) -> Array:
    from proxsuite import proxqp

    return np.asarray(proxqp.dense.solve(*form).x)


def _daqp_in_python_form(qp: FilterQp) -> tuple[Any, ...]:
    return (qp.u_nom, qp.G, qp.g)


def _daqp_in_python_call(*form: Any) -> Array:
    solved = solve_daqp(*form)
    assert solved is not None  # `filter_qps` keeps feasible problems only
    return solved[0]


@dataclass(frozen=True)
class Solver:
    """A way to solve the filter's QP.

    Attributes:
        form: The problem in the library's own form (built before the clock starts).
        call: The library called on that form; the answer u (n,).
    """

    form: Callable[[FilterQp], tuple[Any, ...]]
    call: Callable[..., Array]


SOLVERS: dict[str, Solver] = {
    "compiled": Solver(_compiled_form, _compiled_call),
    "daqp": Solver(_daqp_form, _daqp_call),
    "quadprog": Solver(_quadprog_form, _quadprog_call),
    "proxqp": Solver(_proxqp_form, _proxqp_call),
    # DAQP as the law called it: the u_nom check, the arrays built, the multipliers kept.
    "daqp_in_python": Solver(_daqp_in_python_form, _daqp_in_python_call),
}


def missing_solvers() -> list[str]:
    """The comparison's libraries that are not installed (`pip install -e '.[dev]'`)."""
    missing = []
    for module in ("daqp", "quadprog", "proxsuite"):
        try:
            __import__(module)
        except ImportError:
            missing.append(module)
    return missing


def solve_all(qps: list[FilterQp]) -> dict[str, Array]:
    """Every solver's answers to the QPs, (r, n) each."""
    return {
        name: np.array([solver.call(*solver.form(qp)) for qp in qps])
        for name, solver in SOLVERS.items()
    }


@numba.njit(cache=True, error_model="numpy")
def cbf_each(
    table: CbfTable,
    states: Array,
    T: Array,
    M: Array,
    B: Array,
    limit: Array,
) -> float:
    """The compiled CBF law (`controller.laws.cbf_compiled.cbf_one`) at each state (q, w)
    (r, 2n) at its time T (r,) in turn, p = FK(q), as a compiled loop would call it; with
    limits (n,), the torque rows of M (r, n, n) and B (r, n), without (()), M and B of one
    row, unread. Returns the sum of the u."""
    n, k = states.shape[1] // 2, table.order.shape[0]
    m = k + 2 * limit.shape[0]
    h, G, g, u_nom = np.empty(k), np.empty((m, n)), np.empty(m), np.empty(n)
    u, lam, trig, ends = np.empty(n), np.empty(m), np.empty((n, 2)), np.empty((n, 2))
    lengths = table.gains[2 + 2 * n : 2 + 3 * n]
    total = 0.0
    for j in range(states.shape[0]):
        q, w = states[j, :n], states[j, n:]
        angles_one(q, trig)
        ends_one(lengths, trig, ends)
        row = j if m > k else 0
        cbf_one(table, ends[n - 1], q, w, T[j], M[row], B[row], limit, h, G, g, u_nom, u, lam)
        for i in range(n):
            total += u[i]
    return total
