"""The one vocabulary of outcomes and its priority rule, on both models."""

from __future__ import annotations

import pytest

from sim import Scenario
from sim.integrate.batch import integrate_batch
from sim.integrate.each import integrate_each
from sim.integrate.options import BatchOptions
from sim.outcome import KINEMATIC_OUTCOMES, LETTERS, OUTCOMES, EndState, decide
from sim.stop import Stop
from sim.studies.cells import run_cell
from sim.studies.sweep.domain import initial_state

CROSSED = Stop("crossed", 1.0, "W ee_roof reached 0", function="ee_roof")
SOLVER = Stop("solver", 1.0, "the solver failed")


@pytest.mark.parametrize(
    ("end", "stop", "contact", "saturated", "outcome"),
    [
        ("reached", None, False, False, "reached"),
        ("trapped", None, False, False, "trapped"),
        ("moving", None, False, False, "moving"),
        ("reached", CROSSED, False, False, "crossed"),
        ("reached", SOLVER, False, False, "failed"),
        ("reached", None, True, False, "contact"),
        ("reached", SOLVER, True, True, "contact"),
        ("trapped", SOLVER, False, True, "failed"),
        ("moving", CROSSED, False, True, "saturated"),
        ("trapped", None, False, True, "saturated"),
        ("reached", None, False, True, "reached"),
    ],
)
def test_a_run_that_is_several_outcomes_at_once_takes_the_first_by_priority(
    end: EndState, stop: Stop | None, contact: bool, saturated: bool, outcome: str
) -> None:
    """contact, failed, saturated (unless reached), crossed, then the end state."""
    assert decide(end, stop, contact, saturated) == outcome


def test_every_outcome_has_its_own_letter_and_the_kinematic_ones_are_a_subset() -> None:
    assert len(set(LETTERS.values())) == len(OUTCOMES) == len(LETTERS)
    assert set(KINEMATIC_OUTCOMES) < set(OUTCOMES)


def test_the_same_start_judged_kinematically_and_on_mujoco_has_the_same_outcome_name(
    scenario2: Scenario,
) -> None:
    """Scenario 2's clearance start reaches the target in 10 s on the kinematic model (the
    batched integrator and the per-start one) and on MuJoCo: all three say `reached`."""
    s = scenario2.with_variant("clearance")
    x0 = initial_state(s)[None]
    options = BatchOptions(t_final=10.0, reach_tolerance=0.05)
    batched = integrate_batch(s.controller(), x0, options).outcome_names()
    each = integrate_each(s.controller(), x0, options).outcome_names()
    physics = run_cell(s, 10.0, 0.05).outcome
    assert batched == each == [physics] == ["reached"]
