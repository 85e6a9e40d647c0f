"""Reports, trajectories, stress, comparisons and the bench of an arm of n links, on a
generated three-link arm in Scenario 2's room."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from benchmarks.physics import LINK_SCENARIOS, bench_dynamic
from helpers import THREE_LINKS_TOML, folder_snapshot
from sim.cli import main
from sim.json_document import json_object
from sim.physics.stress import Stress
from sim.runner import run
from sim.scenario import Scenario, load_scenario
from sim.studies.model_comparison_files import compare
from sim.studies.stress_ladder import parse_values, stress_at


@pytest.fixture
def three(tmp_path: Path) -> Path:
    path = tmp_path / "three.toml"
    path.write_text(THREE_LINKS_TOML)
    return path


def test_a_three_link_report_and_csv_have_a_column_and_a_value_per_joint_and_rerun_exactly(
    three: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = three.parent
    argv = ["run", str(three), "--mode", "dynamic", "--t-final", "0.3"]
    files = ["--json", str(folder / "r.json"), "--trajectory", str(folder / "t.csv")]
    assert main([*argv, *files]) == 0
    out = capsys.readouterr().out
    report = json.loads((folder / "r.json").read_text())
    rows = list(csv.reader((folder / "t.csv").open()))
    joints = [f"{name}{k}" for name in ("theta", "omega") for k in (1, 2, 3)]
    assert rows[0] == ["t", "x", "y", *joints, "V", "tau1", "tau2", "tau3"]
    assert all(len(row) == 13 for row in rows)
    peaks = report["max_abs_torque"]
    assert len(peaks) == 3 and len(report["final"]["q"]) == 3
    assert f"peak torques {', '.join(f'{v:.4g}' for v in peaks)} N m" in out
    posture = ", ".join(f"{math.degrees(v):.4g}" for v in report["final"]["q"])
    assert f"final posture theta = {posture} deg" in out
    assert report["scenario_resolved"]["arm"]["lengths"] == [2.0, 2.0, 2.0]
    rerun = ["run", "--from-report", str(folder / "r.json")]
    assert main([*rerun, "--json", str(folder / "again.json")]) == 0
    again = json.loads((folder / "again.json").read_text())
    assert {k: v for k, v in again.items() if k != "versions"} == {
        k: v for k, v in report.items() if k != "versions"
    }


def test_a_report_whose_generated_arm_was_edited_is_refused(
    three: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The report's hash is the generated MJCF's: other lengths make another model."""
    folder = three.parent
    argv = ["run", str(three), "--mode", "dynamic", "--t-final", "0.05"]
    assert main([*argv, "--json", str(folder / "r.json")]) == 0
    report = json.loads((folder / "r.json").read_text())
    report["scenario_resolved"]["arm"]["lengths"] = [2.0, 2.0, 1.9]
    (folder / "r.json").write_text(json.dumps(report))
    capsys.readouterr()
    assert main(["run", "--from-report", str(folder / "r.json")]) == 2
    assert "has changed since the report was made" in capsys.readouterr().err


def test_a_torque_limit_on_one_joint_of_three_saturates_that_joint_only(three: Path) -> None:
    scenario = load_scenario(str(three))
    free = run(scenario, "dynamic", t_final=0.3).trajectory
    limited = run(scenario, "dynamic", t_final=0.3, stress=Stress((1e4, 1e4, 20.0)))
    tau = limited.trajectory.tau
    assert free.tau is not None and tau is not None
    assert np.max(np.abs(free.tau[:, 2])) > 40.0  # the limit bites
    assert np.max(np.abs(tau[:, 2])) == pytest.approx(20.0)
    assert np.max(np.abs(tau[:, :2])) < 1e4
    assert limited.report.summary.physics is not None
    assert limited.report.summary.physics.saturated_steps > 0
    assert json_object(limited.report.settings)["stress"]["torque_limit"] == [1e4, 1e4, 20.0]


def test_one_torque_limit_is_every_joints_and_a_stress_point_may_give_one_per_joint() -> None:
    assert Stress((500.0,)).for_joints(3) == Stress((500.0, 500.0, 500.0))
    values = parse_values("torque_limit", "2000,300:300:20", 3)
    assert values == (2000.0, (300.0, 300.0, 20.0))
    assert stress_at({"torque_limit": values[1]}, 0, 3).torque_limit == (300.0, 300.0, 20.0)


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["run", "{s}", "--mode", "dynamic", "--torque-limit", "500,400"], "2 values for an arm"),
        (["stress", "{s}", "--axis", "torque_limit", "--values", "5:4"], "2 values for an arm"),
        (["stress", "{s}", "--cross", "torque_limit=1:2:3:4"], "4 values for an arm of 3"),
        (["stress", "{s}", "--cross", "noise=1e-4:1e-4:1e-4"], "only torque_limit takes"),
    ],
)
def test_a_per_joint_list_of_the_wrong_length_is_one_line_exit_2_and_writes_nothing(
    three: Path, argv: list[str], named: str, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = three.parent
    args = [a.replace("{s}", str(three)) for a in argv] + ["--json", str(folder / "r.json")]
    if argv[0] == "stress":
        args[-2:] = ["--out", str(folder)]
    before = folder_snapshot(folder)
    capsys.readouterr()
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and named in err, err
    assert folder_snapshot(folder) == before


def test_the_comparison_of_a_three_link_arm_covers_every_joint(three: Path) -> None:
    scenario = load_scenario(str(three))
    report = compare(scenario, three.parent, t_final=1.0, with_convergence=False)
    assert report.max_abs_torque is not None and len(report.max_abs_torque) == 3
    assert report.same_scheme_max_deviation < 1e-9
    summary = (three.parent / "three-paper-lyapunov-compare-t1s-noladder.md").read_text()
    peaks = ", ".join(f"{v:.4g}" for v in report.max_abs_torque)
    assert f"| peak torques | {peaks} N m |" in summary
    assert all((three.parent / name).stat().st_size > 0 for name in report.figures)


def test_the_three_link_bench_retraces_its_closed_loop_and_gives_finite_ratios() -> None:
    scenario: Scenario = load_scenario(str(LINK_SCENARIOS[3]))
    result = bench_dynamic(scenario, t_final=0.2, repeats=1)
    assert result.steps == 200
    ratios = (result.closed_loop_over_bare, result.closed_loop_over_compiled_bare)
    assert all(math.isfinite(r) and r > 0 for r in ratios)
