"""Maps of an arm of n links: a plane of two joints through the start space (`--axes`),
the others at the scenario's start, and the sampled map over every joint."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from helpers import THREE_LINKS_TOML
from sim import Scenario
from sim.cli import main
from sim.json_document import json_object
from sim.scenario import load_scenario
from sim.studies.sweep import roa
from sim.studies.sweep.domain import draw_starts, in_domain, joint_box
from sim.studies.sweep.options import SweepOptions
from sim.studies.sweep.plan import map_plan
from sim.studies.sweep.roa import roa_map, roa_summary


@pytest.fixture(scope="module")
def three_file(tmp_path_factory: pytest.TempPathFactory) -> str:
    path = tmp_path_factory.mktemp("three") / "three.toml"
    path.write_text(THREE_LINKS_TOML)
    return str(path)


@pytest.fixture(scope="module")
def three(three_file: str) -> Scenario:
    return load_scenario(three_file)


def test_a_map_over_theta2_and_theta3_runs_its_cells_with_theta1_at_the_start(
    three: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    ran = []
    real = roa.integrate_starts

    def spy(scenario: Scenario, q: np.ndarray, *args: Any) -> Any:
        ran.append(q.copy())
        return real(scenario, q, *args)

    monkeypatch.setattr(roa, "integrate_starts", spy)
    m = roa_map(map_plan(three, SweepOptions(grid=6, axes=(1, 2), t_final=0.3)))
    (q,) = ran
    assert q.shape == (int(m.plan.inside.sum()), 3) and 0 < len(q) < 36
    np.testing.assert_array_equal(q[:, 0], three.theta0[0])
    cells = {(a, b) for a in m.plan.first for b in m.plan.second}
    assert {(a, b) for a, b in q[:, 1:]} <= cells and len(set(map(tuple, q))) == len(q)
    assert in_domain(three, three.controller(), q).all()
    summary = roa_summary(m)
    grid = json_object(summary.grid)
    assert list(grid)[:3] == ["theta2_deg", "theta3_deg", "at_start_deg"]
    assert grid["theta2_deg"] == grid["theta3_deg"] == [-150.0, 150.0]
    assert grid["at_start_deg"] == {"theta1": 80.0}
    assert summary.outcome_grid.rows.startswith("theta2 ascending")
    assert len(summary.initial_state.run.final_theta_deg) == 3


def test_swapped_axes_give_the_transposed_map(scenario2: Scenario) -> None:
    one = roa_map(map_plan(scenario2, SweepOptions(grid=4, t_final=0.3)))
    other = roa_map(map_plan(scenario2, SweepOptions(grid=4, t_final=0.3, axes=(1, 0))))
    np.testing.assert_array_equal(one.plan.first, other.plan.second)
    np.testing.assert_array_equal(one.outcome_grid().T, other.outcome_grid())
    assert roa_summary(other).outcome_grid.rows.startswith("theta2 ascending")


def test_a_physics_map_of_a_plane_names_its_axes(three_file: str, tmp_path: Path) -> None:
    argv = ["sweep", three_file, "--mode", "dynamic", "--axes", "theta3,theta2", "--grid", "4"]
    assert main([*argv, "--t-final", "0.2", "--workers", "1", "--out", str(tmp_path)]) == 0
    stem = "three-paper-lyapunov-physics-theta3+theta2-grid4-t0.2s"
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"{stem}.json", f"{stem}.png"]
    summary = json.loads((tmp_path / f"{stem}.json").read_text())
    assert list(summary["grid"])[:3] == ["theta3_deg", "theta2_deg", "at_start_deg"]
    inside = summary["grid"]["inside"]
    assert inside > 0 and sum(summary["counts"].values()) == inside
    assert sum(summary["kinematic_to_physics"].values()) == inside


def test_a_draw_of_three_joints_covers_the_box_of_every_joint(three: Scenario) -> None:
    box = joint_box(three)
    assert box == ((0.0, math.pi / 2), (-math.pi, math.pi), (-math.pi, math.pi))
    q = draw_starts(three, three.controller(), 60, seed=2).q
    assert q.shape == (60, 3) and in_domain(three, three.controller(), q).all()
    low, high = np.array(box).T
    assert np.all((q > low) & (q < high))
    assert np.ptp(q[:, 2]) > math.pi / 2  # theta3 drawn, not held at the start


@pytest.mark.parametrize("mode", ["kinematic", "dynamic"])
def test_a_three_link_sampled_map_gives_every_start_an_outcome(
    mode: str, three_file: str, tmp_path: Path
) -> None:
    count = "10" if mode == "kinematic" else "2"
    argv = ["sweep", three_file, "--sample", count, "--t-final", "0.2", "--mode", mode]
    assert main([*argv, "--workers", "1", "--out", str(tmp_path)]) == 0
    (path,) = tmp_path.iterdir()
    summary = json.loads(path.read_text())
    assert summary["sample"]["box_deg"] == [[0.0, 90.0], [-180.0, 180.0], [-180.0, 180.0]]
    assert summary["sample"]["accepted"] == int(count)
    assert sum(s["count"] for s in summary["kinematic"].values()) == int(count)
    if mode == "dynamic":
        assert sum(s["count"] for s in summary["physics"].values()) == int(count)
        assert summary["physics_errors"] == []
