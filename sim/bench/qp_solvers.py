"""The CBF law's QP posed to three solver libraries: DAQP (what the law uses), quadprog
and proxsuite's dense PROXQP, on the same problems, timed side by side, answers compared.

The problems are the filter's own: at every sampled state of a MuJoCo run of the CBF law
under a torque limit (barrier rows and torque rows, M and b from MuJoCo), the QP

    min |u - u_nom|^2  s.t.  G u >= g

where u_nom breaks a row, so that the solver has work to do (where it breaks none, the
law returns u_nom without a solver). Each library is called directly, at its default
tolerances, on the problem already in its own form (the clock times the call alone):

- DAQP:     min 1/2 u'Hu + f'u,  g <= G u <= inf      (H = 2 I, f = -2 u_nom)
- quadprog: min 1/2 u'Hu - a'u,  C' u >= g            (a = 2 u_nom, C = G')
- PROXQP:   min 1/2 u'Hu + f'u,  g <= G u <= inf      (dense backend)

and DAQP as the law calls it (`controller.cbf.solve_qp`: the u_nom check, the arrays
built from G and g, the multipliers), to show what the law's own code adds. quadprog and
proxsuite are development dependencies: the law itself needs only DAQP.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from controller import forward_kinematics
from controller.cbf import NO_BOUND, CbfFilter, hessian, solve_qp
from controller.law import TorqueBounds
from sim.common import Array
from sim.errors import OptionError
from sim.physics.inverse import InverseDynamics
from sim.physics.loop import DynamicOptions, prepare, simulate_dynamic
from sim.physics.stress import Stress
from sim.scenario import Scenario


@dataclass(frozen=True)
class FilterQp:
    """One QP of the filter: min |u - u_nom|^2 s.t. G u >= g.

    Attributes:
        u_nom: The nominal control (2,) [rad/s^2].
        G: Constraint rows (m, 2), barriers first, then the torque rows.
        g: Right-hand sides (m,).
    """

    u_nom: Array
    G: Array
    g: Array


def filter_qps(scenario: Scenario, t_final: float, torque_limit: float) -> list[FilterQp]:
    """The QPs the filter solves at the sampled states of a run, where u_nom breaks a row.

    Args:
        scenario: A scenario whose law is the CBF filter.
        t_final: Length of the run [s].
        torque_limit: Both motors' limit [N m], so that the QPs carry torque rows.
    """
    law = scenario.control_law()
    if not isinstance(law, CbfFilter):
        raise OptionError(f"the QP comparison needs the CBF law; '{scenario.law}' is not it")
    limit = np.array((torque_limit, torque_limit))
    options = DynamicOptions(dt=scenario.dt, stress=Stress(torque_limit=(torque_limit,) * 2))
    tr = simulate_dynamic(scenario, law, t_final, options)
    model, _ = prepare(scenario, options)
    inverse = InverseDynamics(model)
    qps = []
    for t, q, w in zip(tr.t, tr.q, tr.w, strict=True):
        M, b = inverse.dynamics(q, w)
        p = forward_kinematics(law.geometry, q)
        s = law.solve(p, q, w, TorqueBounds(M, b, limit), float(t))
        G, g = s.rows
        if s.feasible and not s.relaxed and not np.all(G @ s.u_nom >= g):
            qps.append(FilterQp(s.u_nom, G, g))
    return qps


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
    import daqp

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


def _law_form(qp: FilterQp) -> tuple[Any, ...]:
    return (qp.u_nom, qp.G, qp.g)


def _law_call(*form: Any) -> Array:
    solved = solve_qp(*form)
    assert solved is not None  # `filter_qps` keeps feasible problems only
    return solved[0]


@dataclass(frozen=True)
class Solver:
    """A way to solve the filter's QP.

    Attributes:
        form: The problem in the library's own form (built before the clock starts).
        call: The library called on that form; the answer u (2,).
    """

    form: Callable[[FilterQp], tuple[Any, ...]]
    call: Callable[..., Array]


SOLVERS: dict[str, Solver] = {
    "daqp": Solver(_daqp_form, _daqp_call),
    "quadprog": Solver(_quadprog_form, _quadprog_call),
    "proxqp": Solver(_proxqp_form, _proxqp_call),
    # DAQP as the law calls it: the u_nom check, the arrays built, the multipliers kept.
    "daqp_in_law": Solver(_law_form, _law_call),
}


def missing_solvers() -> list[str]:
    """The comparison's libraries that are not installed (`pip install -e '.[dev]'`)."""
    missing = []
    for module in ("quadprog", "proxsuite"):
        try:
            __import__(module)
        except ImportError:
            missing.append(module)
    return missing


def solve_all(qps: list[FilterQp]) -> dict[str, Array]:
    """Every solver's answers to the QPs, (n, 2) each."""
    return {
        name: np.array([solver.call(*solver.form(qp)) for qp in qps])
        for name, solver in SOLVERS.items()
    }
