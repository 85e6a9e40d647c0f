"""The controller on MuJoCo's rigid-body arm: contacts, clearances, physics in the loop."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from sim import RunResult, Scenario, run
from sim.json_document import json_object
from sim.physics.loop import DynamicOptions, simulate_dynamic
from sim.physics.stress import Stress
from sim.trajectory import Contact, contact_episodes


@pytest.mark.parametrize("name", ["scenario1", "scenario2"])
def test_the_clearance_variant_reaches_the_target_without_any_contact(
    name: str, dynamic_clearance_runs: dict[str, RunResult]
) -> None:
    """Thickness-aware avoidance: zero contacts, every pair clear, V nonincreasing, reached."""
    result = dynamic_clearance_runs[name]
    summary = result.report.summary
    assert result.ok, summary.stop
    assert summary.physics is not None and summary.physics.contact_count == 0
    assert summary.physics.contact_episodes == []
    assert min(summary.physics.min_clearance.values()) > 0.005
    assert summary.V.monotone, summary.V
    # Scenario 1 creeps in (alpha1 = 110): within 0.05 by t = 15 as the paper says,
    # 0.023 at t = 40; Scenario 2 is within 0.01 by t = 6 (measured 5.45 s).
    reach = summary.time_to_reach
    assert reach["0.05"] is not None and reach["0.05"] < 15.0
    assert summary.final.distance < 0.03
    if name == "scenario2":
        assert reach["0.01"] is not None and reach["0.01"] < 6.0


def test_the_paper_functions_on_the_thick_arm_touch_the_left_wall(
    dynamic_paper_scenario2: RunResult,
) -> None:
    """The literal W_i treat links as lines: link 1's root grazes the left wall; reported."""
    report = json_object(dynamic_paper_scenario2.report)
    assert report["contact_count"] > 0
    assert {(c["geom1"], c["geom2"]) for c in report["contacts"]} == {("link1", "left_wall")}
    assert report["min_clearance"]["link1|left_wall"] < 0
    depths = [c["depth"] for c in report["contacts"]]
    assert max(depths) == pytest.approx(-report["min_clearance"]["link1|left_wall"], rel=1e-6)
    assert all(0.5 < c["t"] < 2.0 for c in report["contacts"])


def test_contact_records_of_consecutive_steps_make_one_episode(
    dynamic_paper_scenario2: RunResult,
) -> None:
    """The 341 records of link 1 on the left wall are one stretch, first to last record."""
    dynamic = dynamic_paper_scenario2.report.summary.physics
    assert dynamic is not None
    [episode] = dynamic.contact_episodes
    times = [c.t for c in dynamic.contacts]
    assert (episode.geom1, episode.geom2) == ("link1", "left_wall")
    assert (episode.start, episode.end) == (min(times), max(times))
    assert episode.max_depth == max(c.depth for c in dynamic.contacts)
    dt = dynamic_paper_scenario2.scenario.dt
    assert round((episode.end - episode.start) / dt) + 1 == dynamic.contact_count


def test_a_step_without_contact_splits_the_episodes_of_a_pair() -> None:
    """Records dt apart are one episode; a gap of one step starts another; pairs apart."""
    records = [
        Contact(0.001, "link1", "left_wall", 1e-4),
        Contact(0.002, "link1", "left_wall", 3e-4),
        Contact(0.002, "link2", "floor", 1e-5),
        Contact(0.004, "link1", "left_wall", 2e-4),
    ]
    episodes = contact_episodes(records, dt=0.001)
    assert [(e.geom1, e.geom2, e.start, e.end, e.max_depth) for e in episodes] == [
        ("link1", "left_wall", 0.001, 0.002, 3e-4),
        ("link2", "floor", 0.002, 0.002, 1e-5),
        ("link1", "left_wall", 0.004, 0.004, 2e-4),
    ]


def test_without_the_right_wall_function_the_end_effector_hits_the_right_wall(
    scenario2: Scenario,
) -> None:
    """Switch W4 off: the first swing carries link 2 into the right wall, and it is seen."""
    blind = replace(scenario2, without=("ee_right_wall",))
    assert "ee_right_wall" not in blind.controller().names
    report = json_object(run(blind, "dynamic", t_final=1.5).report)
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
    a = json_object(run(scenario2, "dynamic", t_final=1.0).report)
    b = json_object(run(scenario2, "dynamic", t_final=1.0).report)
    assert a == b


def test_a_barrier_crossed_between_steps_stops_the_run_and_says_when(
    scenario2: Scenario,
) -> None:
    """dt = 10 ms is too coarse for the first violent second: the run stops at the barrier."""
    result = run(scenario2, "dynamic", dt=0.01, t_final=5.0)
    assert not result.ok
    stop = result.trajectory.stop
    assert stop is not None and stop.kind == "crossed" and stop.time < 5.0
    assert "<= 0 at t = " in str(stop) and "left D(V)" in str(stop)
    assert result.trajectory.t[-1] < 5.0
