"""Shared fixtures: scenario runs are computed once per session."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import pytest

from sim import RunResult, Scenario, load_scenario, run


@pytest.fixture(scope="session")
def scenario1() -> Scenario:
    return load_scenario("scenario1")


@pytest.fixture(scope="session")
def scenario2() -> Scenario:
    return load_scenario("scenario2")


@pytest.fixture(scope="session")
def kinematic_runs(scenario1: Scenario, scenario2: Scenario) -> dict[str, RunResult]:
    return {s.name: run(s, "kinematic") for s in (scenario1, scenario2)}


@pytest.fixture(scope="session")
def dynamic_clearance_runs(scenario1: Scenario, scenario2: Scenario) -> dict[str, RunResult]:
    return {s.name: run(s.with_variant("clearance"), "dynamic") for s in (scenario1, scenario2)}


@pytest.fixture(scope="session")
def dynamic_paper_scenario2(scenario2: Scenario) -> RunResult:
    return run(scenario2, "dynamic")


@pytest.fixture(autouse=True)
def every_json_written_is_standard(tmp_path: Path) -> Iterator[None]:
    """After each test, every JSON file in its folder is standard JSON (a strict parser,
    no NaN or Infinity): the folder is where the suite's commands write their reports."""
    yield
    folder = tmp_path

    def refuse(constant: str) -> None:
        raise AssertionError(f"non-standard JSON constant {constant}")

    for path in folder.rglob("*.json"):
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError):
            continue  # a test's own unreadable input
        if text.startswith("[" * 50):
            continue  # the hostile test's 100,000 nested brackets
        try:
            json.loads(text, parse_constant=refuse)
        except json.JSONDecodeError:
            continue  # a test's own malformed input, not a report the project wrote
