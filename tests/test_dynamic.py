"""The controller on MuJoCo's rigid-body arm: contacts, clearances, physics in the loop."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from sim import RunResult, Scenario, run
from sim.physics.loop import DynamicOptions, Stress, simulate_dynamic


@pytest.mark.parametrize("name", ["scenario1", "scenario2"])
def test_the_clearance_variant_reaches_the_target_without_any_contact(
    name: str, dynamic_clearance_runs: dict[str, RunResult]
) -> None:
    """Thickness-aware avoidance: zero contacts, every pair clear, V nonincreasing, reached."""
    result = dynamic_clearance_runs[name]
    report = result.report
    assert result.ok, report["stop"]
    assert report["contact_count"] == 0
    assert min(report["min_clearance"].values()) > 0.005
    assert report["V"]["monotone"], report["V"]
    # Scenario 1 creeps in (alpha1 = 110): within 0.05 by t = 15 as the paper says,
    # 0.023 at t = 40; Scenario 2 is within 0.01 by t = 6 (measured 5.45 s).
    assert report["time_to_reach"]["0.05"] < 15.0
    assert report["final"]["distance"] < 0.03
    if name == "scenario2":
        assert report["time_to_reach"]["0.01"] < 6.0


def test_the_paper_functions_on_the_thick_arm_touch_the_left_wall(
    dynamic_paper_scenario2: RunResult,
) -> None:
    """The literal W_i treat links as lines: link 1's root grazes the left wall; reported."""
    report = dynamic_paper_scenario2.report
    assert report["contact_count"] > 0
    assert {(c["geom1"], c["geom2"]) for c in report["contacts"]} == {("link1", "left_wall")}
    assert report["min_clearance"]["link1|left_wall"] < 0
    depths = [c["depth"] for c in report["contacts"]]
    assert max(depths) == pytest.approx(-report["min_clearance"]["link1|left_wall"], rel=1e-6)
    assert all(0.5 < c["t"] < 2.0 for c in report["contacts"])


def test_without_the_right_wall_function_the_end_effector_hits_the_right_wall(
    scenario2: Scenario,
) -> None:
    """Switch W4 off: the first swing carries link 2 into the right wall, and it is seen."""
    beta = tuple((n, b) for n, b in scenario2.beta if n != "ee_right_wall")
    blind = replace(scenario2, beta=beta)
    report = run(blind, "dynamic", t_final=1.5).report
    assert report["contact_count"] > 0
    assert "link2|right_wall" in {f"{c['geom1']}|{c['geom2']}" for c in report["contacts"]}
    assert report["min_clearance"]["link2|right_wall"] < 0


def test_with_an_exact_model_the_path_does_not_depend_on_gravity(scenario2: Scenario) -> None:
    """Inverse dynamics cancels gravity exactly: same path, different torques."""
    on = simulate_dynamic(scenario2, scenario2.controller(), 3.0, DynamicOptions())
    off_s = replace(scenario2, gravity=False)
    off = simulate_dynamic(off_s, off_s.controller(), 3.0, DynamicOptions())
    np.testing.assert_allclose(on.q, off.q, atol=1e-9)
    assert on.tau is not None and off.tau is not None
    assert np.max(np.abs(on.tau - off.tau)) > 10.0


def test_a_wrong_mass_in_the_controller_model_changes_the_motion(scenario2: Scenario) -> None:
    """MuJoCo integrates the torques: a 20 % mass error in the inverse model shows."""
    s = scenario2.with_variant("clearance")
    exact = simulate_dynamic(s, s.controller(), 3.0, DynamicOptions())
    wrong = simulate_dynamic(s, s.controller(), 3.0, DynamicOptions(stress=Stress(mass_scale=1.2)))
    assert np.max(np.abs(exact.p - wrong.p)) > 1e-3


def test_the_same_run_twice_gives_identical_numbers(scenario2: Scenario) -> None:
    """Dynamic runs are deterministic to the bit."""
    a = run(scenario2, "dynamic", t_final=1.0).report
    b = run(scenario2, "dynamic", t_final=1.0).report
    assert a == b


def test_a_barrier_crossed_between_steps_stops_the_run_and_says_when(
    scenario2: Scenario,
) -> None:
    """dt = 10 ms is too coarse for the first violent second: the run stops at the barrier."""
    result = run(scenario2, "dynamic", dt=0.01, t_final=5.0)
    assert not result.ok
    stop = result.report["stop"]
    assert stop is not None and "<= 0 at t = " in stop and "left D(V)" in stop
    assert result.trajectory.t[-1] < 5.0
