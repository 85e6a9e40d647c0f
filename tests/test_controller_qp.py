"""The CBF law's compiled QP solver (controller/laws/qp.py) against DAQP, the solver the law
called before: on random QPs, on degenerate ones, on the QPs of real runs, infeasible
ones included."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from benchmarks import qp_solvers
from controller import forward_kinematics
from controller.laws.base import TorqueBounds
from controller.laws.cbf import CbfFilter
from controller.laws.qp import solve_qp
from controller.obstacles import Disc
from sim import Scenario, load_scenario
from sim.folders import MODELS_DIR
from sim.physics.inverse import InverseDynamics
from sim.physics.loop import DynamicOptions, prepare, simulate_dynamic

Qp = tuple[np.ndarray, np.ndarray, np.ndarray]


def _random_qps(count: int, seed: int) -> list[Qp]:
    """Seeded QPs of n = 2, 3 or 5 variables and 1 to 14 rows, right-hand sides of three
    scales: about half of them infeasible."""
    rng = np.random.default_rng(seed)
    qps = []
    for _ in range(count):
        n, m = int(rng.choice([2, 3, 5])), int(rng.integers(1, 15))
        G = rng.normal(size=(m, n))
        g = rng.normal(size=m) * rng.choice([0.1, 1.0, 5.0])
        qps.append((rng.normal(size=n), G, g))
    return qps


def _assert_same_answer(qp: Qp, ours: tuple[np.ndarray, np.ndarray] | None) -> None:
    """The same verdict as DAQP, and where feasible its u to 1e-9 (relative)."""
    theirs = qp_solvers.solve_daqp(*qp)
    assert (ours is None) == (theirs is None), qp
    if ours is not None and theirs is not None:
        np.testing.assert_array_less(np.abs(ours[0] - theirs[0]), 1e-9 * (1 + np.abs(theirs[0])))


def test_on_random_qps_it_finds_daqps_minimiser_and_says_infeasible_where_daqp_does() -> None:
    """3000 seeded QPs: the same verdict on each, the same u to 1e-9 where feasible; among
    them at least 1000 infeasible and 500 with two active rows or more."""
    infeasible = several_active = 0
    for qp in _random_qps(3000, seed=1):
        ours = solve_qp(*qp)
        _assert_same_answer(qp, ours)
        infeasible += ours is None
        several_active += ours is not None and int(np.sum(ours[1] > 0)) >= 2
    assert infeasible >= 1000 and several_active >= 500


def test_its_multipliers_satisfy_the_kkt_conditions_of_its_answer() -> None:
    """On the feasible random QPs: G u >= g, lambda >= 0, 2 (u - u_nom) = G^T lambda and
    lambda_i (G u - g)_i = 0, each to 1e-9 of the problem's scale."""
    for u_nom, G, g in _random_qps(1000, seed=2):
        solved = solve_qp(u_nom, G, g)
        if solved is None:
            continue
        u, lam = solved
        scale = 1.0 + np.abs(g) + np.abs(G) @ np.abs(u)
        slack = G @ u - g
        assert np.all(slack >= -1e-9 * scale) and np.all(lam >= 0.0)
        np.testing.assert_allclose(2 * (u - u_nom), G.T @ lam, atol=1e-9 * (1 + np.max(lam)))
        assert np.all(np.abs(lam * slack) <= 1e-9 * scale * (1 + lam))


def test_where_no_row_is_violated_it_returns_u_nom_itself_and_no_multiplier() -> None:
    """u_nom inside every half-space: u is u_nom to the last bit, every lambda 0."""
    u_nom = np.array([0.3, -0.2])
    G = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]])
    u, lam = solve_qp(u_nom, G, np.array([0.0, -1.0, -1.0])) or (None, None)
    assert u is not None and lam is not None
    np.testing.assert_array_equal(u, u_nom)
    np.testing.assert_array_equal(lam, np.zeros(3))


@pytest.mark.parametrize(
    ("rows", "g", "feasible"),
    [
        ([[0.0, 0.0]], [1.0], False),  # 0 >= 1: a disc at the shoulder, no u moves it
        ([[0.0, 0.0], [1.0, 0.0]], [-1.0, 2.0], True),  # 0 >= -1 holds for every u
        ([[1.0, 0.0], [1.0, 0.0]], [2.0, 2.0], True),  # a row twice, active
        ([[1.0, 0.0], [2.0, 0.0], [1.0, 1e-3]], [2.0, 4.0, 2.0], True),  # three alike
        ([[1.0, 0.0], [-1.0, 0.0]], [2.0, -1.0], False),  # 2 <= u_1 <= 1
        ([[1.0, 0.0], [-1.0, 0.0]], [2.0, -2.0], True),  # u_1 = 2: both active
        ([[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]], [1.0, 1.0, -1.5], False),  # a triangle
    ],
)
def test_degenerate_rows_get_daqps_verdict_and_answer(
    rows: list[list[float]], g: list[float], feasible: bool
) -> None:
    """Zero rows, repeated, parallel and opposed rows, three that have no common point:
    the verdict stated here, DAQP's too, and DAQP's u where there is one."""
    qp = (np.array([0.5, 0.25]), np.array(rows), np.array(g))
    ours = solve_qp(*qp)
    assert (ours is not None) == feasible
    _assert_same_answer(qp, ours)


def _pillar(scenario: Scenario) -> Scenario:
    """A scenario with a pillar on link 2's path (tests/test_controller_cbf_discs.py)."""
    return dataclasses.replace(scenario, obstacles=(Disc.fixed("pillar", (1.8, 2.5), 0.2),))


@pytest.mark.parametrize(
    ("arm", "torque_limit", "pillar", "rows"),
    [
        ("two links", None, False, (10, 2)),
        ("two links", 500.0, False, (14, 2)),
        ("two links", None, True, (12, 2)),
        ("two links", 500.0, True, (16, 2)),
        ("five links", 500.0, False, (38, 5)),
    ],
)
def test_on_the_qps_of_real_runs_it_gives_daqps_u_and_multipliers(
    scenario2: Scenario,
    arm: str,
    torque_limit: float | None,
    pillar: bool,
    rows: tuple[int, int],
) -> None:
    """The QPs the filter solves in 3 s of Scenario 2 (clearance; 2 s of its five-link
    arm), where u_nom breaks a row, with and without torque rows, with and without a
    pillar's rows: u to 1e-9 and the multipliers to 1e-6 (relative) of DAQP's; every QP
    has a row active."""
    if arm == "two links":
        scenario, t_final = scenario2.with_variant("clearance").with_law("cbf"), 3.0
    else:
        path = MODELS_DIR / "examples" / "scenario2-five-links.toml"
        scenario, t_final = load_scenario(str(path)).with_law("cbf"), 2.0
    scenario = _pillar(scenario) if pillar else scenario
    qps = qp_solvers.filter_qps(scenario, t_final, torque_limit)
    assert len(qps) >= 20
    for qp in qps:
        assert qp.G.shape == rows
        ours, theirs = solve_qp(qp.u_nom, qp.G, qp.g), qp_solvers.solve_daqp(qp.u_nom, qp.G, qp.g)
        assert ours is not None and theirs is not None
        np.testing.assert_array_less(np.abs(ours[0] - theirs[0]), 1e-9 * (1 + np.abs(theirs[0])))
        np.testing.assert_array_less(np.abs(ours[1] - theirs[1]), 1e-6 * (1 + np.abs(theirs[1])))
        assert np.any(ours[1] > 0)


def test_where_motors_too_weak_make_the_laws_qp_infeasible_it_says_so_where_daqp_does(
    scenario2: Scenario,
) -> None:
    """At the 201 sampled angles of 2 s of Scenario 2 (clearance, CBF law), with seeded
    joint rates of 3 rad/s or so, the law's QP with torque rows of motors of 10, 100 and
    1000 N m (M and b from MuJoCo): the same verdict as DAQP on each and its u where
    feasible; at least 300 infeasible and 200 feasible with a row active."""
    scenario = scenario2.with_variant("clearance").with_law("cbf")
    law = scenario.control_law()
    assert isinstance(law, CbfFilter)
    options = DynamicOptions(dt=scenario.dt)
    tr = simulate_dynamic(scenario, law, 2.0, options)
    inverse = InverseDynamics(prepare(scenario, options)[0])
    rng = np.random.default_rng(4)
    infeasible = active = 0
    for t, q in zip(tr.t, tr.q, strict=True):
        w = rng.normal(0.0, 3.0, 2)
        M, b = inverse.dynamics(q, w)
        for limit in (10.0, 100.0, 1000.0):
            torque = TorqueBounds(M, b, np.full(2, limit))
            u_nom, _, G, g = law.qp_rows(forward_kinematics(law.geometry, q), q, w, torque, t)
            ours = solve_qp(u_nom, G, g)
            _assert_same_answer((u_nom, G, g), ours)
            infeasible += ours is None
            active += ours is not None and bool(np.any(ours[1] > 0))
    assert infeasible >= 300 and active >= 200
