"""The CBF-QP safety filter (controller/laws/cbf.py): its terms, its QP and its guarantee."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from benchmarks.qp_solvers import daqp_filter
from controller import forward_kinematics
from controller.avoidance import AffineAvoidance
from controller.laws.base import TorqueBounds
from controller.laws.cbf import CbfFilter, CbfGains
from controller.obstacles import Disc, ObstacleAvoidance
from controller.params import ArmGeometry, ParameterError, Target
from helpers import BlindRoof, assert_barrier_terms_are_derivatives
from sim import Scenario
from sim.integrate.kinematic import simulate_kinematic
from sim.physics.loop import DynamicOptions, simulate_dynamic
from sim.physics.stress import Stress
from sim.studies.sweep.domain import random_configurations


def _filter(scenario: Scenario) -> CbfFilter:
    """The scenario's CBF law: its W_i as barriers, the gains of its [law.cbf]."""
    law = scenario.with_law("cbf").control_law()
    assert isinstance(law, CbfFilter)
    return law


def _random_states(scenario: Scenario, n: int, seed: int) -> list[tuple[np.ndarray, ...]]:
    q = random_configurations(scenario, scenario.controller(), n, seed)
    w = np.random.default_rng(seed).normal(0.0, 2.0, (n, 2))
    return [
        (forward_kinematics(scenario.geometry, qi), qi, wi) for qi, wi in zip(q, w, strict=True)
    ]


def test_far_from_every_obstacle_the_filter_is_inactive(scenario2: Scenario) -> None:
    """At rest, elbow down, every h_i at least 0.57 (m or rad) away and the pull towards
    the target moderate: u is u_nom exactly and no multiplier is active."""
    cbf = _filter(scenario2.with_variant("clearance"))
    for degrees in ((36.5, 61.5), (39.5, 54.2)):
        q = np.radians(degrees)
        solution = cbf.solve(forward_kinematics(cbf.geometry, q), q, np.zeros(2))
        assert np.min(solution.h) > 0.57
        assert np.array_equal(solution.u, solution.u_nom)
        assert np.all(solution.multipliers == 0.0) and solution.feasible


def test_the_barrier_terms_are_the_derivatives_of_h_along_the_motion(
    scenario2: Scenario,
) -> None:
    """a = dh/dq and c = w^T H w against central differences of h(q + t w), seeded."""
    assert_barrier_terms_are_derivatives(_filter(scenario2), _random_states(scenario2, 20, seed=7))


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
    """From 10 seeded starts at rest in D(V), 2 s of the kinematic closed loop under the
    filter: no W_i reaches 0 (the run would stop) and the smallest stays >= -1e-9. Among
    them is a run the filter holds against a barrier (some W_i down to under 1 % of its
    start), a run that could cross one."""
    scenario = {"scenario1": scenario1, "scenario2": scenario2}[name].with_variant("clearance")
    cbf = _filter(scenario)
    q = random_configurations(scenario, scenario.controller(), 10, seed=1)
    pressed = 0
    for qi in q:
        x0 = np.concatenate((forward_kinematics(cbf.geometry, qi), qi, np.zeros(2)))
        tr = simulate_kinematic(cbf, x0, 2.0)
        assert tr.stop is None, (qi, tr.stop)
        assert float(np.min(tr.W)) >= -1e-9
        pressed += int(np.any(np.min(tr.W, axis=0) < 0.01 * tr.W[0]))
    assert pressed >= 1


def test_a_relaxed_qp_names_a_smallest_set_of_rows_that_contradict(scenario2: Scenario) -> None:
    """The scenario's start, turning at 3 rad/s toward the roof, with motors of 1 N m: the
    QP with torque rows is infeasible; the named rows (a barrier and torque bounds, at most
    three) have no common u, while dropping any one of them leaves a feasible set."""
    from controller.laws.qp import solve_qp

    cbf = _filter(scenario2.with_variant("clearance"))
    q, w = np.array(scenario2.theta0), np.array([-3.0, -3.0])
    p = forward_kinematics(cbf.geometry, q)
    torque = TorqueBounds(np.diag([15.0, 3.0]), np.zeros(2), np.array([1.0, 1.0]))
    s = cbf.solve(p, q, w, torque)
    assert s.feasible and s.relaxed and 1 <= len(s.conflict) <= 3
    assert any(n in cbf.names for n in s.conflict)
    assert any(n.startswith("tau") for n in s.conflict)
    full = cbf.solve(p, q, w, TorqueBounds(torque.M, torque.b, np.array([1e9, 1e9])))
    G, g = full.rows
    order = [*cbf.names, "tau1 <= 1", "tau2 <= 1", "tau1 >= -1", "tau2 >= -1"]
    rows = [order.index(n) for n in s.conflict]
    limit = 1.0 - 1e-4  # TORQUE_INSIDE
    g_tight = np.concatenate((g[: len(cbf.names)], torque.b - limit, -limit - torque.b))
    assert solve_qp(s.u_nom, G[rows], g_tight[rows]) is None
    for left_out in range(len(rows)):
        kept = rows[:left_out] + rows[left_out + 1 :]
        assert solve_qp(s.u_nom, G[kept], g_tight[kept]) is not None
    note = cbf.command(p, q, w, torque).note
    assert note == f"relaxed: {', '.join(s.conflict)} contradict, torque rows dropped"


def test_an_infeasible_qp_names_a_smallest_set_of_barriers_that_contradict() -> None:
    """Barriers q1 >= 0.2 and q1 <= 0.1 have no common safe set: among them and a distant
    floor, the search names exactly those two, and u falls back to u_nom."""

    def barrier(name: str, coefficients: tuple[float, ...], offset: float) -> AffineAvoidance:
        return AffineAvoidance(name, name, coefficients, offset)  # type: ignore[arg-type]

    zero = (0.0,) * 8
    floor = barrier("floor", (0.0, 1.0, *zero[2:]), 10.0)
    above = barrier("q1_above", (0.0, 0.0, 1.0, *zero[3:]), -0.2)
    below = barrier("q1_below", (0.0, 0.0, -1.0, *zero[3:]), 0.1)
    cbf = CbfFilter(
        ArmGeometry((1.0, 1.0)),
        Target(1.0, 0.5),
        CbfGains((1.0, 1.0), (2.0, 2.0), 1.0, 2.0),
        (floor, above, below),
    )
    q, w = np.array([0.15, 0.3]), np.zeros(2)
    s = cbf.solve(forward_kinematics(cbf.geometry, q), q, w)
    assert not s.feasible and s.conflict == ("q1_above", "q1_below")
    np.testing.assert_array_equal(s.u, s.u_nom)


class OwnAffine(AffineAvoidance):
    """A user's subclass of the affine family: it may change `evaluate`."""


class OwnDisc(ObstacleAvoidance):
    """A user's subclass of the disc family."""


def test_the_filter_refuses_any_function_but_affine_and_obstacle_ones_in_one_line(
    scenario2: Scenario,
) -> None:
    """Scenario 2's walls and a pillar's rows are taken; a user's own function, and a
    user's subclass of either family (its curvature is not the family's), are each a
    ParameterError of one line that names it and its class."""
    scenario = dataclasses.replace(scenario2, obstacles=(Disc.fixed("pillar", (1.8, 2.5), 0.2),))
    law = _filter(scenario)
    wall = next(f for f in law.barriers if isinstance(f, AffineAvoidance))
    disc = next(f for f in law.barriers if isinstance(f, ObstacleAvoidance))
    assert disc.name == "pillar_link1"
    for own in (
        BlindRoof(),
        OwnAffine("own_wall", "a wall", wall.coefficients, wall.offset),
        OwnDisc("own_disc", "a disc", disc.obstacle, 1, disc.lengths),
    ):
        with pytest.raises(ParameterError, match="affine or obstacle") as err:
            CbfFilter(law.geometry, law.target, law.gains, (*law.barriers, own))
        message = str(err.value)
        assert own.name in message and type(own).__name__ in message and "\n" not in message


def test_gains_whose_barrier_polynomial_oscillates_are_refused() -> None:
    """k1^2 < 4 k0 (complex roots, h may overshoot below 0): a ParameterError."""
    with pytest.raises(ParameterError, match="k1\\^2 >= 4 k0"):
        CbfGains(kp=(1.0, 1.0), kd=(1.0, 1.0), k0=100.0, k1=1.0)


@pytest.mark.parametrize("name", ["scenario1", "scenario2"])
def test_on_mujoco_the_filter_keeps_the_thick_arm_off_every_wall_and_reaches(
    name: str, scenario1: Scenario, scenario2: Scenario
) -> None:
    """Clearance margins, the scenario's own start, on MuJoCo under the CBF law to 16 s and
    10 s (3 s and more after each first comes within 0.01 m, at 13 s and 6 s): no contact,
    every clearance positive, within 0.01 m of the target, no stop."""
    from sim import run

    scenario = {"scenario1": scenario1, "scenario2": scenario2}[name]
    t_final = {"scenario1": 16.0, "scenario2": 10.0}[name]
    result = run(scenario.with_variant("clearance").with_law("cbf"), "dynamic", t_final=t_final)
    summary = result.report.summary
    assert summary.physics is not None and summary.physics.contact_count == 0
    assert min(summary.physics.min_clearance.values()) > 0.0
    assert summary.stop is None and summary.final.distance < 0.01


def test_at_500_n_m_the_filter_crosses_no_barrier_where_the_papers_law_does(
    scenario2: Scenario,
) -> None:
    """Scenario 2, clearance, both motors limited to 500 N m: the paper's law is carried
    across W4 into the right wall; the CBF law crosses nothing and touches nothing."""
    from sim import run
    from sim.physics.stress import Stress

    s = scenario2.with_variant("clearance")
    limit = Stress(torque_limit=(500.0, 500.0))
    paper = run(s, "dynamic", t_final=3.0, stress=limit).report.summary
    cbf = run(s.with_law("cbf"), "dynamic", t_final=3.0, stress=limit).report.summary
    assert paper.stop is not None and paper.stop.function == "ee_right_wall"
    assert cbf.stop is None and cbf.physics is not None and cbf.physics.contact_count == 0
    assert cbf.physics.saturated_steps == 0  # asked within the limit, not clipped to it


def test_the_torque_rows_hold_the_motors_within_a_limit_that_binds(scenario1: Scenario) -> None:
    """Scenario 1 asks the CBF law for 1726 N m (at its start: the first second shows it);
    at 200 N m the QP's torque rows keep every command within the limit (no step
    saturates) and the arm still reaches 0.05 m."""
    from sim import run
    from sim.physics.stress import Stress

    s = scenario1.with_law("cbf")
    free = run(s, "dynamic", t_final=1.0).report.summary
    held = run(s, "dynamic", t_final=10.0, stress=Stress(torque_limit=(200.0, 200.0)))
    summary = held.report.summary
    assert free.physics is not None and max(free.physics.max_abs_torque or [0.0]) > 1000.0
    assert summary.physics is not None and summary.physics.saturated_steps == 0
    assert max(summary.physics.max_abs_torque or [0.0]) <= 200.0
    assert summary.time_to_reach["0.05"] is not None and summary.physics.law_notes == {}


def test_the_compiled_solver_quadprog_and_proxqp_find_daqps_answers_to_the_filters_qps(
    scenario2: Scenario,
) -> None:
    """The QPs the filter solves in 3 s of Scenario 2 at 500 N m (14 rows, u_nom breaking
    one): the law's compiled solver and quadprog give DAQP's u to 1e-9 (relative), PROXQP
    to its looser 1e-3, and DAQP as the law called it exactly DAQP's."""
    from benchmarks import qp_solvers

    scenario = scenario2.with_variant("clearance").with_law("cbf")
    qps = qp_solvers.filter_qps(scenario, 3.0, 500.0)
    answers = qp_solvers.solve_all(qps)
    scale = 1.0 + np.abs(answers["daqp"])
    assert len(qps) >= 20 and qps[0].G.shape == (14, 2)
    assert np.all(np.abs(answers["compiled"] - answers["daqp"]) <= 1e-9 * scale)
    assert np.all(np.abs(answers["quadprog"] - answers["daqp"]) <= 1e-9 * scale)
    assert np.all(np.abs(answers["proxqp"] - answers["daqp"]) <= 1e-3 * scale)
    np.testing.assert_array_equal(answers["daqp_in_python"], answers["daqp"])


def _pillar(scenario: Scenario) -> Scenario:
    """A pillar on link 2's path (tests/test_controller_cbf_discs.py)."""
    return dataclasses.replace(scenario, obstacles=(Disc.fixed("pillar", (1.8, 2.5), 0.2),))


@pytest.mark.parametrize(
    ("mode", "limit", "variant", "pillar"),
    [
        ("kinematic", None, "clearance", False),
        ("dynamic", None, "clearance", False),
        ("dynamic", 500.0, "clearance", False),
        ("dynamic", None, "paper", False),  # the thick arm on the thin arm's barriers: contacts
        ("kinematic", None, "clearance", True),
        ("dynamic", 500.0, "clearance", True),
    ],
)
def test_whole_runs_of_the_compiled_law_are_those_of_its_qp_solved_by_daqp(
    scenario2: Scenario, mode: str, limit: float | None, variant: str, pillar: bool
) -> None:
    """2 s of Scenario 2 (clearance; on MuJoCo with and without motors of 500 N m; with a
    pillar too; and the paper's margins, whose thick arm touches the walls), the law as it
    is and as it was (`DaqpFilter`: its QP solved by DAQP through Python): the same stop,
    law notes, saturated steps and contacts (pair, step; depth to 1e-6 m), contacts in the
    paper variant only; angles, rates, end-effector, barriers and torques to 1e-6. The
    runs press on barriers: u differs from u_nom at some samples."""
    scenario = scenario2.with_variant(variant).with_law("cbf")
    scenario = _pillar(scenario) if pillar else scenario
    law = _filter(scenario)
    runs = []
    for each in (law, daqp_filter(law)):
        if mode == "kinematic":
            runs.append(simulate_kinematic(each, scenario.initial_state(False), 2.0))
        else:
            stress = Stress() if limit is None else Stress(torque_limit=(limit, limit))
            runs.append(simulate_dynamic(scenario, each, 2.0, DynamicOptions(stress=stress)))
    ours, theirs = runs
    assert ours.stop == theirs.stop and ours.law_notes == theirs.law_notes
    assert ours.saturated_steps == theirs.saturated_steps
    assert [(c.t, c.geom1, c.geom2) for c in ours.contacts] == [
        (c.t, c.geom1, c.geom2) for c in theirs.contacts
    ]
    assert bool(ours.contacts) == (variant == "paper")
    depths = [[c.depth for c in run.contacts] for run in runs]
    np.testing.assert_allclose(*depths, atol=1e-6)
    np.testing.assert_array_equal(ours.t, theirs.t)
    for name in ("p", "q", "w", "W", "tau"):
        mine, other = getattr(ours, name), getattr(theirs, name)
        assert (mine is None) == (other is None) == (mode == "kinematic" and name == "tau")
        if mine is not None:
            np.testing.assert_allclose(mine, other, rtol=1e-6, atol=1e-6, err_msg=name)
    pressed = 0
    for p, q, w, t in zip(ours.p, ours.q, ours.w, ours.t, strict=True):
        s = law.solve(p, q, w, None, float(t))
        pressed += int(not np.array_equal(s.u, s.u_nom))
    assert pressed >= 10
