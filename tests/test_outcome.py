"""The one vocabulary of outcomes and its priority rule, on both models."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import Any

import pytest

from sim import Scenario
from sim.cli import main
from sim.integrate.batch import integrate_batch
from sim.integrate.options import BatchOptions
from sim.integrate.per_start import integrate_each
from sim.json_document import json_value
from sim.outcome import (
    KINEMATIC_OUTCOMES,
    LETTERS,
    OUTCOMES,
    REACH_TOLERANCE,
    REST_SPEED,
    EndState,
    Verdict,
    decide,
    end_state,
    end_state_compiled,
    judge_end,
)
from sim.stop import Stop
from sim.studies.judged_runs import run_cell
from sim.studies.sweep.domain import initial_state

ROOT = Path(__file__).resolve().parent.parent
CLEARANCE = ["scenario2", "--mode", "dynamic", "--avoidance", "clearance"]
CROSSED = Stop(kind="crossed", time=1.0, function="ee_roof", message="W ee_roof reached 0")
SOLVER = Stop(kind="solver", time=1.0, message="the solver failed")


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


@pytest.mark.parametrize("near", [False, True])
@pytest.mark.parametrize("settles", [False, True])
@pytest.mark.parametrize("at_rest", [False, True])
def test_the_end_state_rule_is_one_rule_compiled_and_in_python(
    near: bool, settles: bool, at_rest: bool
) -> None:
    """Reached near the target where it settles, trapped elsewhere at rest, else moving;
    the integrator's compiled rule is the same function."""
    expected = "reached" if near and settles else "trapped" if not near and at_rest else "moving"
    assert OUTCOMES[end_state(near, settles, at_rest)] == expected
    assert end_state_compiled(near, settles, at_rest) == end_state(near, settles, at_rest)


@pytest.mark.parametrize(
    ("distance", "w", "end"),
    [
        (0.5 * REACH_TOLERANCE, [0.5, -0.5], "reached"),  # near counts as settled, however fast
        (2 * REACH_TOLERANCE, [0.5 * REST_SPEED, -0.5 * REST_SPEED], "trapped"),
        (2 * REACH_TOLERANCE, [0.5 * REST_SPEED, 2 * REST_SPEED], "moving"),
        (float("nan"), [float("nan"), 0.0], "moving"),
    ],
)
def test_a_run_without_a_potential_to_consult_is_judged_by_distance_and_rates(
    distance: float, w: list[float], end: str
) -> None:
    assert judge_end(distance, w) == end


def test_a_verdict_keeps_what_decided_it() -> None:
    v = Verdict.of("reached", SOLVER, contact=False, saturated=True)
    assert v.outcome == "failed"
    assert json_value(v) == {
        "outcome": "failed",
        "outcome_flags": {"end": "reached", "contact": False, "saturated": True, "stop": "solver"},
    }


@pytest.mark.parametrize(
    ("argv", "outcome", "flags"),
    [
        (["scenario1", "--t-final", "1"], "moving", {"end": "moving"}),
        (
            ["scenario2", "--mode", "dynamic", "--t-final", "3"],
            "contact",
            {"contact": True},
        ),
        (
            [*CLEARANCE, "--t-final", "0.5", "--torque-limit", "5000"],
            "saturated",
            {"saturated": True},
        ),
    ],
    ids=["kinematic", "contact", "torque limit"],
)
def test_a_run_report_and_its_line_say_how_the_run_ended_and_what_decided_it(
    argv: list[str],
    outcome: str,
    flags: dict[str, object],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    path = tmp_path / "r.json"
    assert main(["run", *argv, "--json", str(path)]) == 0
    report = json.loads(path.read_text())
    assert report["outcome"] == outcome
    assert report["outcome_flags"].items() >= flags.items()
    assert _decided(report["outcome_flags"]) == outcome
    first = capsys.readouterr().out.splitlines()[0]
    assert first.split(": ", 1)[1].startswith(outcome)


def test_a_report_written_before_runs_carried_an_outcome_still_reruns(tmp_path: Path) -> None:
    """`run --from-report` of a report without `outcome`, `outcome_flags` and
    `schema_version` (as every report was before them) repeats the run, and the new
    report has them."""
    first, old, second = tmp_path / "a.json", tmp_path / "old.json", tmp_path / "b.json"
    assert main(["run", "scenario1", "--t-final", "1", "--json", str(first)]) == 0
    report = json.loads(first.read_text())
    del report["outcome"], report["outcome_flags"], report["schema_version"]
    old.write_text(json.dumps(report))
    assert main(["run", "--from-report", str(old), "--json", str(second)]) == 0
    assert second.read_bytes() == first.read_bytes()


def _decided(flags: dict[str, Any]) -> str:
    """The outcome the priority rule gives the flags of a report."""
    stop = None if flags["stop"] is None else Stop(kind=flags["stop"], time=0.0, message="")
    return decide(flags["end"], stop, flags["contact"], flags["saturated"])


def _kind(path: Path) -> str:
    return "laws" if "-laws-" in path.name else "compare" if "-compare" in path.name else "run"


def _verdicts(path: Path) -> list[tuple[str, dict[str, Any], dict[str, Any]]]:
    """(outcome, flags, the run's own fields) of each run a committed report holds."""
    report = json.loads(path.read_text())
    if "rows" in report:  # compare-laws: one run per row
        return [(r["outcome"], r["outcome_flags"], r) for r in report["rows"]]
    if "same_scheme_max_deviation" in report:  # compare: the dynamic run's fields only
        return [
            (
                report["outcome"][mode],
                report["outcome_flags"][mode],
                report if mode == "dynamic" else {},
            )
            for mode in ("kinematic", "dynamic")
        ]
    return [(report["outcome"], report["outcome_flags"], report)] if "settings" in report else []


def test_every_committed_report_says_how_each_run_ended_as_its_own_numbers_do() -> None:
    """Each run of every run, compare and compare-laws report in renders/: its outcome is
    the priority rule's of its flags, and the flags are its own contacts, saturated steps
    and stop."""
    checked: Counter[str] = Counter()
    for path in sorted((ROOT / "renders").glob("*.json")):
        for outcome, flags, fields in _verdicts(path):
            assert _decided(flags) == outcome, path.name
            if "contact_count" in fields:
                assert flags["contact"] == (fields["contact_count"] > 0), path.name
            if "saturated_steps" in fields:
                assert flags["saturated"] == (fields["saturated_steps"] > 0), path.name
            if "stop" in fields:
                stop = fields["stop"]
                assert flags["stop"] == (None if stop is None else stop["kind"]), path.name
            checked[_kind(path)] += 1
    assert set(checked) == {"run", "compare", "laws"}, checked  # a walk that found each kind
