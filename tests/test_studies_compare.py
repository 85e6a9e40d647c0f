"""Kinematic against dynamic: where the difference comes from, and the comparison outputs."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from sim import RunResult, Scenario
from sim.cli import main
from sim.integrate.kinematic import simulate_kinematic, simulate_semi_implicit_euler
from sim.json_document import json_object
from sim.studies.model_comparison import convergence, ee_deviation, run_pair
from sim.studies.model_comparison_files import compare


def test_mujoco_euler_is_the_semi_implicit_euler_scheme_to_rounding(
    scenario2: Scenario, dynamic_clearance_runs: dict[str, RunResult]
) -> None:
    """Over Scenario 2 (no contact): MuJoCo and the stepped kinematic model agree to 1e-9."""
    s = scenario2.with_variant("clearance")
    dynamic = dynamic_clearance_runs["scenario2"].trajectory
    assert dynamic.contacts == [] and dynamic.t[-1] == pytest.approx(40.0)
    same = simulate_semi_implicit_euler(
        s.controller(), np.array(s.theta0), np.array(s.omega0), s.dt, 40.0
    )
    assert np.max(ee_deviation(same, dynamic)) < 1e-9


def test_with_contacts_the_two_part_only_at_the_first_contact(
    scenario2: Scenario, dynamic_paper_scenario2: RunResult
) -> None:
    """Paper functions: agreement to 1e-9 until link 1 touches the wall, then the contact
    shows (within the 3 s stepped here: the first contact is at 1.18 s)."""
    dynamic = dynamic_paper_scenario2.trajectory
    first = dynamic.contacts[0].t
    same = simulate_semi_implicit_euler(
        scenario2.controller(), np.array(scenario2.theta0), np.array(scenario2.omega0), 1e-3, 3.0
    )
    deviation = ee_deviation(dynamic, same)  # on the stepped model's sample times
    assert 0.5 < first < 2.0
    assert np.max(deviation[same.t < first]) < 1e-9
    assert np.max(deviation[same.t > first + 0.1]) > 1e-3


@pytest.mark.parametrize(("name", "bound"), [("scenario1", 0.012), ("scenario2", 0.002)])
def test_at_dt_1ms_the_arm_stays_near_the_continuous_solution(
    name: str, bound: float, dynamic_clearance_runs: dict[str, RunResult]
) -> None:
    """Measured after the first 0.5 s: Scenario 1 within 0.012, Scenario 2 within 0.002."""
    result = dynamic_clearance_runs[name]
    s = result.scenario
    x0 = s.initial_state(fk_start=True)
    continuous = simulate_kinematic(s.controller(), x0, 40.0)
    dynamic = result.trajectory
    deviation = ee_deviation(continuous, dynamic)
    assert np.max(deviation[dynamic.t >= 0.5]) < bound
    assert np.max(deviation[dynamic.t >= 0.5]) > bound / 10  # the bound is a measured one


def test_the_deviation_shrinks_like_dt(scenario1: Scenario) -> None:
    """Over dt = 4, 2, 1, 0.5 ms the observed order of convergence is between 0.8 and 1.2."""
    table = convergence(scenario1, integrators=("euler",), t_final=5.0)
    row = table["euler"]
    assert all(d is not None for d in row.max_ee_deviation)
    assert row.order is not None and 0.8 < row.order < 1.2
    assert row.max_ee_deviation == sorted(row.max_ee_deviation, reverse=True)


def test_the_report_numbers_are_those_of_the_runs(
    scenario2: Scenario, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every deviation in the JSON is recomputed here from the runs themselves. (The
    figures are not drawn here: the next test checks them.)"""
    import matplotlib.pyplot as plt

    monkeypatch.setattr(
        "sim.studies.model_comparison_files.save_figure", lambda fig, _path: plt.close(fig)
    )
    s = scenario2.with_variant("clearance")
    report = compare(s, tmp_path, t_final=2.0, with_convergence=False)
    pair = run_pair(s, 2.0, s.dt)
    deviation = ee_deviation(pair.kinematic, pair.dynamic)
    assert report.max_ee_deviation == float(deviation.max())
    assert report.rms_ee_deviation == float(np.sqrt(np.mean(deviation**2)))
    assert report.same_scheme_max_deviation == float(
        ee_deviation(pair.same_scheme, pair.dynamic).max()
    )
    assert report.contact_count == len(pair.dynamic.contacts)
    written = tmp_path / "scenario2-clearance-lyapunov-compare-t2s-noladder.json"
    document = json.loads(written.read_text())
    assert document.pop("schema_version") == 2
    assert document == json.loads(json.dumps(json_object(report)))
    assert "| same-scheme deviation" in written.with_suffix(".md").read_text()


def test_the_plots_are_written_and_not_blank(tmp_path: Path) -> None:
    """compare writes every figure it lists, each an image with real content."""
    assert (
        main(
            ["compare", "scenario1", "--t-final", "2", "--no-convergence", "--out", str(tmp_path)]
        )
        == 0
    )
    written = tmp_path / "scenario1-paper-lyapunov-compare-t2s-noladder.json"
    report = json.loads(written.read_text())
    assert len(report["figures"]) == 5
    for name in report["figures"]:
        image = matplotlib.image.imread(tmp_path / name)
        assert image.shape[0] > 300 and image.shape[1] > 300
        assert np.std(image[..., :3]) > 0.05, name


def test_a_comparison_whose_run_fails_says_so_and_exits_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A dynamic run that leaves D(V) (dt too coarse) is a one-line failure, exit code 1."""
    scenario = tmp_path / "coarse.toml"
    text = (Path(__file__).parents[1] / "models" / "scenario2.toml").read_text()
    scenario.write_text(text.replace("dt = 0.001", "dt = 0.01"))
    assert (
        main(
            [
                "compare",
                str(scenario),
                "--t-final",
                "2",
                "--no-convergence",
                "--out",
                str(tmp_path),
            ]
        )
        == 1
    )
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "the dynamic run stopped" in err and "left D(V)" in err
    assert not list(tmp_path.glob("*.json"))
