"""The paper's two simulations on the kinematic model (thresholds in the README)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from controller import AvoidanceTerm, forward_kinematics
from helpers import BlindRoof
from sim import RunResult, Scenario
from sim.integrate.kinematic import simulate_kinematic


def test_table_I_initial_condition_is_forward_kinematics(scenario1: Scenario) -> None:
    """(-3 sqrt(3)/2, 3/2) = FK(pi/2, 2 pi/3) to rounding."""
    assert scenario1.theta0 == pytest.approx((math.pi / 2, 2 * math.pi / 3), abs=1e-15)
    fk = forward_kinematics(scenario1.geometry, np.array(scenario1.theta0))
    np.testing.assert_allclose(fk, (-3 * math.sqrt(3) / 2, 1.5), atol=1e-14)
    assert scenario1.omega0 == pytest.approx((math.pi / 90, math.pi / 90), abs=1e-16)


def test_table_V_initial_condition_is_forward_kinematics_rounded(scenario2: Scenario) -> None:
    """(2.95, 0.52) is FK(7 pi/18, -2 pi/3) = (2.9544, 0.5209) rounded to two decimals."""
    assert scenario2.theta0 == pytest.approx((7 * math.pi / 18, -2 * math.pi / 3), abs=1e-15)
    fk = forward_kinematics(scenario2.geometry, np.array(scenario2.theta0))
    assert scenario2.ee0 == (2.95, 0.52)
    np.testing.assert_allclose(np.round(fk, 2), scenario2.ee0)
    assert 0.004 < math.hypot(*(fk - scenario2.ee0)) < 0.005


@pytest.mark.parametrize("name", ["scenario1", "scenario2"])
def test_V_never_increases_and_every_W_stays_positive(
    name: str, kinematic_runs: dict[str, RunResult]
) -> None:
    """Along both integrated scenarios V is nonincreasing and the state stays in D(V)."""
    result = kinematic_runs[name]
    assert result.ok
    tr = result.trajectory
    assert np.max(np.diff(tr.V)) <= 1e-9 * tr.V[0]
    assert result.report.summary.V.monotone
    assert np.all(tr.W > 0)
    assert tr.t[-1] == pytest.approx(40.0)


def test_scenario_1_reaches_the_target_as_the_paper_says(
    kinematic_runs: dict[str, RunResult],
) -> None:
    """'Reaches its final configuration in about 15 units of time': within 0.05 by t = 15."""
    summary = kinematic_runs["scenario1"].report.summary
    assert summary.distance_at["15"] < 0.05
    reach = summary.time_to_reach["0.05"]
    assert reach is not None and 12.0 < reach < 15.0
    assert summary.final.distance < 0.03
    assert 0.69 < summary.min_W["singular_zero"] < 0.72


def test_scenario_2_reaches_the_target_as_the_paper_says(
    kinematic_runs: dict[str, RunResult],
) -> None:
    """'Reaches its final configuration in about 10 units of time': within 0.01 by t = 10."""
    summary = kinematic_runs["scenario2"].report.summary
    assert summary.distance_at["10"] < 0.01
    reach = summary.time_to_reach["0.01"]
    assert reach is not None and reach < 10.0
    assert summary.final.distance < 1e-4
    # NOTES.md: link 1 comes within about 0.018 rad of the left wall near t = 1.3.
    assert 0.015 < summary.min_W["link1_left_wall"] < 0.02


def test_the_printed_offset_of_x1_x2_keeps_its_size(kinematic_runs: dict[str, RunResult]) -> None:
    """x1' is exactly d/dt FK, so |(x1, x2) - FK(q)| stays at Table V's 0.0045."""
    residual = kinematic_runs["scenario2"].report.fk_residual
    assert residual is not None
    assert residual.initial == pytest.approx(0.00451, abs=1e-4)
    assert residual.max_change < 1e-6


def test_a_run_that_leaves_the_domain_stops_and_says_which_W(scenario2: Scenario) -> None:
    """Integration stops at W_i = 0 instead of going on through the sign change."""
    terms = (*scenario2.controller().terms, AvoidanceTerm(BlindRoof(), 1.0))
    c = replace(scenario2.controller(), terms=terms)
    x0 = scenario2.initial_state(fk_start=True)
    tr = simulate_kinematic(c, x0, t_final=20.0)
    assert tr.stop is not None and tr.stop.kind == "crossed" and tr.stop.function == "blind_roof"
    assert str(tr.stop).startswith("W blind_roof reached 0 at t = ")
    assert tr.t[-1] < 20.0
    assert np.all(tr.W[:, -1] > 0)
    assert np.max(tr.p[:, 1]) < 5.0 + 1e-9


def test_a_run_past_its_step_budget_fails_with_its_samples_until_then(
    scenario2: Scenario,
) -> None:
    """LSODA held to 500 steps (Scenario 2 takes 2,670 to 40 s): the run stops as the
    solver's failure, says the budget, and keeps its samples up to the failure; a batch
    of such runs counts them failed."""
    from sim.integrate.options import BatchOptions
    from sim.integrate.per_start import integrate_each
    from sim.outcome import FAILED

    x0 = scenario2.initial_state(fk_start=False)
    tr = simulate_kinematic(scenario2.controller(), x0, 40.0, max_steps=500)
    assert tr.stop is not None and tr.stop.kind == "solver"
    assert str(tr.stop).endswith(": it took 500 steps, its budget")
    assert 0 < tr.t[-1] <= tr.stop.time < 40.0 and len(tr.t) > 1
    batch = integrate_each(scenario2.controller(), x0[None], BatchOptions(max_steps=500))
    assert batch.outcome.tolist() == [FAILED]


def test_a_redundant_arm_at_its_target_is_judged_reached() -> None:
    """Three links from rest at (26.25, 105, -90) deg reach scenario3's target to 1e-6 m
    by 40 s. V is flat along the arm's self-motions there, so H is only semi-definite and
    its smallest eigenvalue is rounding of either sign (here about -1e-4 of the largest);
    the judge asks no curvature of a redundant arm at its target."""
    from sim.folders import MODELS_DIR
    from sim.integrate.batch import integrate_batch, states_at_rest
    from sim.integrate.options import BatchOptions
    from sim.outcome import REACHED
    from sim.scenario import load_scenario

    s = load_scenario(str(MODELS_DIR / "scenario3.toml")).with_variant("clearance")
    x0 = states_at_rest(s.geometry, np.radians([[26.25, 105.0, -90.0]]))
    result = integrate_batch(s.controller(), x0, BatchOptions(t_final=40.0))
    assert result.distance[0] < 1e-6
    assert result.outcome[0] == REACHED


def test_a_redundant_arms_posture_drifts_onto_a_barrier_once_its_hand_is_at_the_target() -> None:
    """From rest at (9.9, 118.8, -90) deg three links reach scenario3's target, and then
    the posture drifts along its self-motions until link 2's far end is within 1e-6 of
    the left wall's margin: V = F (1 + S) bounds F S, not S, so the barriers lose their
    hold as F goes to 0 (LSODA at rtol 1e-10 and MuJoCo cross W = 0 at about 28 s)."""
    from sim.folders import MODELS_DIR
    from sim.integrate.batch import integrate_batch, states_at_rest
    from sim.integrate.options import BatchOptions
    from sim.scenario import load_scenario

    s = load_scenario(str(MODELS_DIR / "scenario3.toml")).with_variant("clearance")
    x0 = states_at_rest(s.geometry, np.radians([[9.9, 118.8, -90.0]]))
    early = integrate_batch(s.controller(), x0, BatchOptions(t_final=10.0, settle=False))
    late = integrate_batch(s.controller(), x0, BatchOptions(t_final=30.0, settle=False))
    k = late.names.index("p2_left_wall")
    assert late.distance[0] < 1e-6 and int(np.argmin(late.min_W[0])) == k
    assert early.min_W[0, k] > 1e-2 and late.min_W[0, k] < 1e-6


def test_the_judge_takes_the_newton_step_of_a_five_link_state() -> None:
    """A five-link start at rest is slow, so the judge takes its Newton step and its
    length over the joints (np.hypot of five of them raised a TypeError). Far from the
    target and by no minimum (H has a negative eigenvalue) it is moving."""
    from sim.folders import MODELS_DIR
    from sim.integrate.batch import states_at_rest
    from sim.integrate.judge import judge
    from sim.integrate.kinematic import split_state
    from sim.integrate.options import BatchOptions
    from sim.outcome import MOVING
    from sim.scenario import load_scenario

    s = load_scenario(str(MODELS_DIR / "examples" / "scenario2-five-links.toml"))
    c = s.controller()
    x = states_at_rest(s.geometry, np.array([s.theta0]))
    p, q, w = split_state(x)
    assert judge(c, x, c.evaluate(p, q, w).G, BatchOptions()).tolist() == [MOVING]
