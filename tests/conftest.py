"""Shared fixtures: scenario runs are computed once per session."""

from __future__ import annotations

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
