"""The CBF-QP safety filter (controller/cbf.py): its terms, its QP and its guarantee."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller import AffineAvoidance, forward_kinematics
from controller.cbf import CbfFilter, CbfGains, TorqueBounds
from controller.params import ParameterError
from sim import Scenario
from sim.integrate.kinematic import simulate_kinematic
from sim.studies.sweep.domain import random_configurations

GAINS = CbfGains(kp=(1.0, 1.0), kd=(100.0, 100.0), k0=25.0, k1=10.0)


def _filter(scenario: Scenario) -> CbfFilter:
    terms = scenario.controller().terms
    barriers = tuple(t.function for t in terms if isinstance(t.function, AffineAvoidance))
    return CbfFilter(scenario.geometry, scenario.target, GAINS, barriers)


def _random_states(scenario: Scenario, n: int, seed: int) -> list[tuple[np.ndarray, ...]]:
    q = random_configurations(scenario, scenario.controller(), n, seed)
    w = np.random.default_rng(seed).normal(0.0, 2.0, (n, 2))
    return [
        (forward_kinematics(scenario.geometry, qi), qi, wi) for qi, wi in zip(q, w, strict=True)
    ]


def test_far_from_every_obstacle_the_filter_is_inactive(scenario2: Scenario) -> None:
    """At rest, elbow down, every h_i at least 0.48 (m or rad) away: u is u_nom exactly
    and no multiplier is active."""
    cbf = _filter(scenario2.with_variant("clearance"))
    for degrees in ((30.0, 90.0), (40.0, 70.0)):
        q = np.radians(degrees)
        solution = cbf.solve(forward_kinematics(cbf.geometry, q), q, np.zeros(2))
        assert np.min(solution.h) > 0.48
        assert np.array_equal(solution.u, solution.u_nom)
        assert np.all(solution.multipliers == 0.0) and solution.feasible


def test_the_barrier_terms_are_the_derivatives_of_h_along_the_motion(
    scenario2: Scenario,
) -> None:
    """a = dh/dq and c = w^T H w against central differences of h(q + t w), seeded."""
    cbf = _filter(scenario2)
    geometry = cbf.geometry

    def h(q: np.ndarray) -> np.ndarray:
        return cbf.barrier_terms(forward_kinematics(geometry, q), q, np.zeros(2))[0]

    for p, q, w in _random_states(scenario2, 20, seed=7):
        _, a, c = cbf.barrier_terms(p, q, w)
        eps = 1e-5
        along = (h(q + eps * w) - h(q - eps * w)) / (2 * eps)
        curvature = (h(q + eps * w) - 2 * h(q) + h(q - eps * w)) / eps**2
        np.testing.assert_allclose(a @ w, along, rtol=1e-7, atol=1e-8)
        np.testing.assert_allclose(c, curvature, rtol=1e-4, atol=1e-4)


@pytest.mark.parametrize("with_torque", [False, True])
def test_the_qp_answer_satisfies_its_kkt_conditions(
    scenario2: Scenario, with_torque: bool
) -> None:
    """At 50 seeded states (near walls too): stationarity 2 (u - u_nom) = G^T lambda,
    G u >= g, lambda >= 0 and lambda_i (G u - g)_i = 0, checked here, not read off the
    solver's status; with torque rows from a made-up inertia, the same."""
    cbf = _filter(scenario2.with_variant("clearance"))
    rng = np.random.default_rng(3)
    active = 0
    for p, q, w in _random_states(scenario2.with_variant("clearance"), 50, seed=11):
        torque = None
        if with_torque:
            M = np.array([[15.0, 3.0 * math.cos(q[1])], [3.0 * math.cos(q[1]), 3.0]])
            torque = TorqueBounds(M, rng.normal(0.0, 50.0, 2), np.array([2000.0, 2000.0]))
        s = cbf.solve(p, q, w, torque)
        if not s.feasible or s.relaxed:
            continue
        G, g = s.rows
        slack = G @ s.u - g
        scale = 1.0 + np.abs(g)
        np.testing.assert_allclose(2 * (s.u - s.u_nom), G.T @ s.multipliers, atol=1e-6)
        assert np.all(slack >= -1e-6 * scale)
        assert np.all(s.multipliers >= 0.0)
        assert np.all(np.abs(s.multipliers * slack) <= 1e-6 * scale * (1 + s.multipliers))
        active += int(np.any(s.multipliers > 0))
    assert active >= 3  # the states near walls do engage the filter


@pytest.mark.parametrize("name", ["scenario1", "scenario2"])
def test_every_barrier_stays_nonnegative_on_the_kinematic_model(
    name: str, scenario1: Scenario, scenario2: Scenario
) -> None:
    """From 100 seeded starts at rest in D(V), 2 s of the kinematic closed loop under the
    filter: no W_i reaches 0 (the run would stop) and the smallest stays >= -1e-9."""
    scenario = {"scenario1": scenario1, "scenario2": scenario2}[name].with_variant("clearance")
    cbf = _filter(scenario)
    q = random_configurations(scenario, scenario.controller(), 100, seed=5)
    for qi in q:
        x0 = np.concatenate((forward_kinematics(cbf.geometry, qi), qi, np.zeros(2)))
        tr = simulate_kinematic(cbf, x0, 2.0)
        assert tr.stop is None, (qi, tr.stop)
        assert float(np.min(tr.W)) >= -1e-9


def test_gains_whose_barrier_polynomial_oscillates_are_refused() -> None:
    """k1^2 < 4 k0 (complex roots, h may overshoot below 0): a ParameterError."""
    with pytest.raises(ParameterError, match="k1\\^2 >= 4 k0"):
        CbfGains(kp=(1.0, 1.0), kd=(1.0, 1.0), k0=100.0, k1=1.0)
