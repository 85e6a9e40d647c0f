"""The scenario type: it validates itself however it is made, with typed errors."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from sim import Scenario
from sim.errors import OutsideDomain, ScenarioError, SimError
from sim.scenario.file import load_scenario, parse_scenario


def test_a_scenario_changed_with_replace_is_validated_again(scenario2: Scenario) -> None:
    """dataclasses.replace cannot make a scenario with an unknown beta name."""
    with pytest.raises(
        ScenarioError, match=r"unknown key 'beta.ee_rooof'; did you mean 'ee_roof'"
    ):
        replace(scenario2, beta=(*scenario2.beta, ("ee_rooof", 1.0)))


@pytest.mark.parametrize(
    ("theta1_deg", "message"),
    [(95.0, "initial elbow .* is outside the rectangle"), (89.0, r"W link1_left_wall = ")],
)
def test_a_start_outside_the_domain_is_its_own_error_class(
    scenario2: Scenario, theta1_deg: float, message: str
) -> None:
    """Link 1 beyond the left wall, or inside its clearance margin, is OutsideDomain."""
    clearance = scenario2.with_variant("clearance")
    with pytest.raises(OutsideDomain, match=message) as caught:
        replace(clearance, theta0=(math.radians(theta1_deg), clearance.theta0[1]), ee0=None)
    assert isinstance(caught.value, ScenarioError) and isinstance(caught.value, SimError)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("variant", "thick", "avoidance.variant must be one of"),
        ("safety_margin", -0.1, "safety_margin must be >= 0"),
        ("dt", 0.0, "physics.dt must be a finite number > 0"),
        ("t_final", math.inf, "t_final must be a finite number > 0"),
        ("name", "a b", "must be letters, digits"),
    ],
)
def test_a_field_outside_its_range_is_refused_on_construction(
    scenario2: Scenario, field: str, value: object, message: str
) -> None:
    """Every field the file parser checks is checked again by the type itself."""
    with pytest.raises(ScenarioError, match=message):
        replace(scenario2, **{field: value})


def test_with_variant_gives_a_validated_scenario_of_that_variant(scenario2: Scenario) -> None:
    """The clearance variant of Scenario 2 has its margins and its own betas."""
    clearance = scenario2.with_variant("clearance")
    assert clearance.variant == "clearance" and clearance.margins().link1_angle > 0
    assert clearance.betas()["link1_left_wall"] == 0.1


def _without_model(scenario: Scenario, arm: dict[str, object]) -> dict[str, object]:
    """The scenario's document with no `model` key and `arm` as its `[arm]` table."""
    document = scenario.resolved()
    del document["model"]
    return {**document, "arm": arm}


def test_a_scenario_without_a_model_runs_on_an_arm_generated_from_its_lengths(
    scenario2: Scenario,
) -> None:
    """Lengths, radius and masses make the arm; the resolved document, with no `model`,
    gives the same scenario back, and the report hashes the generated MJCF's text."""
    arm = {"lengths": [3.0, 3.0], "radius": 0.03, "masses": [1.5, 1.0]}
    scenario = parse_scenario(_without_model(scenario2, arm), scenario2.source)
    assert scenario.model_path is None
    assert scenario.arm.radii == (0.03, 0.03) and scenario.arm.masses == (1.5, 1.0)
    document = scenario.resolved()
    assert "model" not in document and document["arm"] == arm
    assert parse_scenario(document, scenario2.source) == scenario
    files = scenario.model_files()
    assert files.path is None and files.paths == ()
    assert files.sha256() != scenario2.model_files().sha256()


@pytest.mark.parametrize(
    ("arm", "keep_model", "message"),
    [
        ({"lengths": [3.0]}, False, r"arm.lengths must be a list of 2 to 12 .*, got 1 values"),
        ({"lengths": []}, False, r"arm.lengths must be a list of 2 to 12 .*, got 0 values"),
        ({"lengths": [0.4] * 13}, False, r"arm.lengths must be a list of 2 to 12 .*, got 13"),
        ({"lengths": "3, 3"}, False, r"arm.lengths must be a list of 2 to 12 .*, got '3, 3'"),
        ({"lengths": [3.0, 0.0]}, False, r"arm.lengths\[1\] must be > 0, got 0.0"),
        ({"lengths": [3.0, math.inf]}, False, r"arm.lengths\[1\] must be finite, got inf"),
        ({"lengths": [3.0, 3.0], "l1": 3.0}, False, r"arm.lengths and arm.l1, arm.l2 given"),
        ({}, False, r"missing field 'arm.lengths' \(or, for two links, 'arm.l1' and"),
        ({"l1": 3.0, "l2": 3.0, "radius": 2.0}, False, r"radius 2.0 m is too thick for the"),
        ({"l1": 3.0, "l2": 3.0, "masses": [1.0]}, False, r"arm.masses must be a list of 2 "),
        ({"l1": 3.0, "l2": 3.0, "masses": [1.0, -1.0]}, False, r"arm.masses\[1\] must be > 0"),
        ({"lengths": [2.0] * 3, "radius": 1.5}, False, r"radius 1.5 m is too thick"),
        ({"lengths": [2.0] * 3}, False, r"initial.theta_deg must be a list of 3 numbers \(one"),
        ({"l1": 3.0, "l2": 3.0, "radius": 0.03}, True, r"arm.radius is an input of a gener"),
        ({"lengths": [3.0] * 3}, True, r"arm.xml has 2 joints but the scenario's arm gives 3"),
        ({"lengths": [3.0, 2.5]}, True, r"arm.l2 = 2.5 but model .*arm.xml has l2 = 3.0"),
    ],
)
def test_a_bad_arm_table_is_one_line_naming_the_field_and_what_is_allowed(
    scenario2: Scenario, arm: dict[str, object], keep_model: bool, message: str
) -> None:
    """One link, none, thirteen, a non-number, non-positive or non-finite lengths, both
    spellings, a radius or masses that do not fit, a generator input beside a model, a
    model whose hinges disagree in count or length, three links with a start of two
    joints: a ScenarioError of one line."""
    document = (
        {**scenario2.resolved(), "arm": arm} if keep_model else _without_model(scenario2, arm)
    )
    with pytest.raises(ScenarioError, match=message) as caught:
        parse_scenario(document, scenario2.source)
    assert "\n" not in str(caught.value)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"target": {"x": 5.0, "y": 4.5}}, r"target \(5.0, 4.5\) is 6.7268 m from the shoulder"),
        ({"target": {"x": 0.01, "y": 2.0}}, r"not inside the rectangle .* margin 0.025 m"),
        ({"gains": {"alpha": [100.0, 100.0]}}, r"gains.alpha must be a list of 3 numbers"),
        ({"avoidance": {"without": ["p4_roof"]}}, r"avoidance.without: p4_roof"),
    ],
)
def test_a_three_link_scenario_refuses_a_target_it_cannot_take_in_one_line(
    change: dict[str, object], message: str
) -> None:
    """Scenario 3 with a target beyond its 6 m reach, one inside the clearance variant's
    end-effector margin (x < 0.025 m), two gains for three joints, or a function it lacks
    switched off: one line, naming what is wrong."""
    s = load_scenario("scenario3")
    document = s.resolved()
    document["avoidance"] = {**document["avoidance"], "variant": "clearance"}
    with pytest.raises(ScenarioError, match=message) as caught:
        parse_scenario({**document, **change}, s.source)
    assert "\n" not in str(caught.value)
