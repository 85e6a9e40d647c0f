"""The scenario type: it validates itself however it is made, with typed errors."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from sim import Scenario
from sim.errors import OutsideDomain, ScenarioError, SimError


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
