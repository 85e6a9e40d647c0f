"""Stress grids: crossed stress axes over a sample of starts, on the physics maps' runner."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sim import Scenario
from sim.cli import main
from sim.json_document import json_object
from sim.studies.stress_grid import crossed_axes, stress_grid
from sim.studies.stress_ladder import stress_sweep


def test_a_grid_runs_every_crossed_point_from_every_start(scenario2: Scenario) -> None:
    """2 torque limits x 2 noise levels, 3 starts each: 4 points, each with 3 outcomes,
    its stress carrying both axes."""
    s = scenario2.with_variant("clearance")
    axes = crossed_axes(["torque_limit=2000,20000", "noise=0,1e-4"], 2)
    summary = json_object(stress_grid(s, axes, 2, 0.5, 0, 0.01, workers=1))
    assert [p["values"] for p in summary["points"]] == [
        {"torque_limit": t, "noise": n} for t in (2000.0, 20000.0) for n in (0.0, 1e-4)
    ]
    for point in summary["points"]:
        assert sum(point["counts"].values()) == len(point["outcomes"]) == 3
        assert point["stress"]["torque_limit"] == [point["values"]["torque_limit"]] * 2
        assert point["stress"]["noise"] == [
            point["values"]["noise"],
            10 * point["values"]["noise"],
        ]


def test_the_grid_and_the_ladder_judge_the_own_start_alike(scenario2: Scenario) -> None:
    """One runner: the grid's own-start run at 2000 N m is the ladder's, outcome and
    final distance; and it is a contact (link 2 into the right wall), not a success."""
    s = scenario2.with_variant("clearance")
    grid = stress_grid(s, crossed_axes(["torque_limit=2000"], 2), 0, 0.5, 0, 0.01, workers=1)
    ladder = stress_sweep(s, {"torque_limit": (2000.0,)}, 0.5, workers=1)
    rung = ladder.axes["torque_limit"][0].run
    assert grid.points[0].runs.runs[0] == rung
    assert rung.outcome == "contact" and rung.first_contact is not None
    assert rung.first_contact.pair == "link2|right_wall"


def test_a_tight_torque_limit_saturates_where_the_ideal_loop_does_not(scenario2: Scenario) -> None:
    """With 1000 N m some first swing saturates; the same starts on the ideal loop (the
    grid's baseline) have no `saturated` run."""
    s = scenario2.with_variant("clearance")
    grid = stress_grid(s, crossed_axes(["torque_limit=1000"], 2), 4, 0.3, 1, 0.01, workers=1)
    tight = json_object(grid)
    assert tight["points"][0]["counts"]["saturated"] >= 1
    assert tight["ideal"]["counts"]["saturated"] == 0
    assert tight["ideal"]["stress"]["torque_limit"] is None
    assert sum(tight["ideal"]["counts"].values()) == 5 == len(tight["starts"]["initial_min_W"])


def test_the_grid_command_writes_its_summary_and_table(tmp_path: Path) -> None:
    """`stress --cross` writes NAME-VARIANT-LAW-stress-grid-*.json (strict JSON) and its
    PNG, the crossed axis and each option that is not the default in the name."""
    argv = ["stress", "scenario1", "--cross", "control_every=1,5", "--starts", "1"]
    argv += ["--t-final", "0.2", "--workers", "1", "--out", str(tmp_path), "--quiet"]
    assert main(argv) == 0
    stem = "scenario1-paper-lyapunov-stress-grid-control_every1,5-starts1-t0.2s"
    summary = json.loads((tmp_path / f"{stem}.json").read_text())
    assert summary["starts"]["count"] == 2 and len(summary["points"]) == 2
    assert (tmp_path / f"{stem}.png").stat().st_size > 10_000


def test_a_grid_counts_the_runs_whose_law_relaxed_its_qp_and_prints_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Class 9: a torque limit no QP can keep relaxes the CBF law's QP from the scenario's
    own start at once, and never on the ideal loop: the grid JSON and the point's line
    say so, as the axis stress and `run` do."""
    argv = ["stress", "scenario2", "--avoidance", "clearance", "--law", "cbf", "--starts", "0"]
    argv += ["--cross", "torque_limit=0.001", "--t-final", "0.05", "--workers", "1"]
    assert main([*argv, "--out", str(tmp_path), "--quiet"]) == 0
    name = "scenario2-clearance-cbf-stress-grid-torque_limit0.001-starts0-t0.05s.json"
    summary = json.loads((tmp_path / name).read_text())
    assert summary["points"][0]["runs_with_law_notes"] == {"relaxed": 1}
    assert summary["ideal"]["runs_with_law_notes"] == {}
    assert "; runs with law notes: relaxed 1\n" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["--cross", "torque_limit"], "--cross must be AXIS=V1,V2"),
        (["--cross", "gravity=1"], "stress axis 'gravity' unknown"),
        (["--cross", "noise=1e-5", "--cross", "noise=1e-4"], "names 'noise' twice"),
        (
            ["--cross", "noise=0", "--cross", "mass_scale=1", "--cross", "control_every=1"],
            "1 to 2 axes",
        ),
        (["--cross", "noise=0", "--axis", "noise"], "--cross replaces --axis"),
        (["--cross", "control_every=1.5"], "whole numbers"),
        (["--cross", "torque_limit=abc"], "--cross torque_limit must be numbers"),
        (["--cross", "torque_limit=1,2", "--starts", "1000000"], "points x starts"),
    ],
)
def test_a_bad_grid_is_one_line_and_exit_2(
    argv: list[str], named: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Malformed, unknown, repeated or too many axes, and too many runs: refused first."""
    assert main(["stress", "scenario1", *argv, "--out", str(tmp_path)]) == 2  # bar on
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and named in err, err
    assert list(tmp_path.iterdir()) == []
