"""Physics maps: the map's cells as MuJoCo runs, beside the kinematic map."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import pytest

from sim import Scenario
from sim.cli import main
from sim.json_document import json_value
from sim.outcome import OUTCOMES
from sim.studies.judged_runs import run_cell, starting_at
from sim.studies.sweep.options import SweepOptions
from sim.studies.sweep.physics import CellError, physics_map, physics_summary
from sim.studies.sweep.plan import map_plan
from sim.studies.sweep.roa import roa_map


def test_a_start_far_from_every_wall_reaches_the_target_on_mujoco(scenario2: Scenario) -> None:
    """Elbow down, mid-rectangle: reached on the thick arm, no contact, no stop."""
    start = starting_at(scenario2, (math.radians(30.0), math.radians(100.0)), (0.0, 0.0))
    run = run_cell(start, 40.0, 0.01)
    assert run.outcome == "reached" and run.first_contact is None and run.stop is None
    assert run.final_distance is not None and run.final_distance < 0.01


def test_scenario_2s_own_start_touches_the_left_wall_on_mujoco(scenario2: Scenario) -> None:
    """The paper variant's thick link 1 grazes the left wall (the dynamic run's 341 records)."""
    run = run_cell(replace(scenario2, ee0=None), 3.0, 0.01)
    assert run.outcome == "contact" and run.first_contact is not None
    assert run.first_contact.pair == "link1|left_wall"
    assert 1.1 < run.first_contact.t < 1.3 and run.first_contact.depth > 0


def test_the_map_does_not_depend_on_the_number_of_workers(scenario2: Scenario) -> None:
    """One worker or two: the same summary, byte for byte, and each cell has an outcome."""
    s = scenario2.with_variant("clearance")
    one, two = (
        physics_map(map_plan(s, SweepOptions(grid=6, t_final=2.0, tolerance=0.01)), workers=n)
        for n in (1, 2)
    )
    text = [json.dumps(json_value(physics_summary(m)), indent=2) for m in (one, two)]
    assert text[0] == text[1]
    assert sum(one.counts().values()) == int(one.plan.inside.sum()) > 0


def test_the_kinematic_and_physics_verdicts_are_compared_cell_by_cell(
    scenario2: Scenario,
) -> None:
    """Every inside cell appears once in kinematic_to_physics, both sides named in the one
    vocabulary; the own start's region (link 1 near the left wall) gives contacts only on
    MuJoCo."""
    options = SweepOptions(grid=8, t_final=3.0)
    kinematic = roa_map(map_plan(scenario2, options))
    physics = physics_map(
        map_plan(scenario2, SweepOptions(grid=8, t_final=3.0, tolerance=0.01)), workers=1
    )
    summary = physics_summary(physics, kinematic)
    assert summary.kinematic_to_physics is not None
    assert sum(summary.kinematic_to_physics.values()) == int(physics.plan.inside.sum())
    pairs = [key.split(" -> ") for key in summary.kinematic_to_physics]
    assert {o for pair in pairs for o in pair} <= set(OUTCOMES)
    assert set(kinematic.result.counts()) <= set(summary.counts) == set(OUTCOMES)
    assert summary.counts["contact"] > 0 and kinematic.result.counts()["crossed"] == 0


def test_a_physics_map_refuses_what_it_does_not_make(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--only params with --mode dynamic: one line, exit 2."""
    argv = ["sweep", "scenario2", "--mode", "dynamic", "--only", "params"]
    assert main([*argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: "), err
    assert list(tmp_path.iterdir()) == []


def test_a_cell_mujoco_fails_on_is_reported_and_the_others_kept(
    scenario2: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A ModelError in one cell: that cell `failed` with its error, every other one runs."""
    from sim.errors import ModelError
    from sim.physics.stress import Stress
    from sim.studies import judged_runs

    real = judged_runs.run_cell
    calls = []

    def fail_second(
        scenario: Scenario, t_final: float, tolerance: float, stress: Stress
    ) -> judged_runs.CellRun:
        calls.append(1)
        if len(calls) == 2:
            raise ModelError("MuJoCo failed during the run: mj_stackAlloc: out of memory")
        return real(scenario, t_final, tolerance, stress)

    monkeypatch.setattr(judged_runs, "run_cell", fail_second)
    m = physics_map(
        map_plan(
            scenario2.with_variant("clearance"), SweepOptions(grid=5, t_final=0.5, tolerance=0.01)
        ),
        workers=1,
    )
    summary = physics_summary(m)
    assert summary.counts["failed"] == 1 and len(m.runs) == int(m.plan.inside.sum()) > 2
    assert summary.errors == [CellError(1, str(m.runs[1].error))]
    assert "out of memory" in summary.errors[0].error


def test_a_worker_that_dies_is_one_line_not_a_traceback() -> None:
    """A worker process ended from inside (as MuJoCo's fatal error ends it): BackendError."""
    import os

    from sim.errors import BackendError
    from sim.studies.parallel import map_ordered

    with pytest.raises(BackendError, match="a worker process died") as caught:
        map_ordered(os._exit, [3, 3], workers=2)
    assert "\n" not in str(caught.value)
