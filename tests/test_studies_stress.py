"""Physics under stress, and independent runs on a process pool or a Dask cluster."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sim import Scenario, run
from sim.cli import main
from sim.json_document import json_object
from sim.physics.loop import DynamicOptions, simulate_dynamic
from sim.physics.stress import Stress
from sim.studies.judged_runs import Cell, own_cell, run_cells


def test_too_tight_a_torque_limit_changes_the_outcome_and_the_report_says_so(
    scenario2: Scenario,
) -> None:
    """500 N m cannot hold Scenario 2's first swing: saturation, then a barrier crossed."""
    s = scenario2.with_variant("clearance")
    ideal = json_object(run(s, "dynamic", t_final=1.0).report)
    tight = run(s, "dynamic", t_final=1.0, stress=Stress(torque_limit=(500.0, 500.0)))
    tight = json_object(tight.report)
    assert ideal["stop"] is None and ideal["saturated_steps"] == 0
    assert tight["saturated_steps"] > 0
    assert tight["stop"]["kind"] == "crossed" and "left D(V)" in tight["stop"]["message"]
    assert max(tight["max_abs_torque"]) <= 500.0
    assert tight["physics"]["torque_limit"] == [500.0, 500.0]


def test_the_controller_holds_its_torques_between_updates(scenario1: Scenario) -> None:
    """With control_every = 5 the applied torque changes only every fifth step."""
    options = DynamicOptions(output_step=1e-3, stress=Stress(control_every=5))
    tr = simulate_dynamic(scenario1, scenario1.controller(), 0.1, options)
    assert tr.tau is not None
    changes = np.flatnonzero(np.any(np.diff(tr.tau[:-1], axis=0) != 0, axis=1)) + 1
    assert len(changes) > 0 and np.all(changes % 5 == 0)


def test_measurement_noise_is_seeded(scenario1: Scenario) -> None:
    """The same seed gives the same run, another seed another."""

    def final(seed: int) -> np.ndarray:
        options = DynamicOptions(stress=Stress(noise=(1e-3, 1e-2), seed=seed))
        return simulate_dynamic(scenario1, scenario1.controller(), 0.5, options).q[-1]

    assert np.array_equal(final(1), final(1))
    assert not np.array_equal(final(1), final(2))


def test_a_mass_error_leaves_a_steady_offset_under_gravity(scenario1: Scenario) -> None:
    """The controller's gravity torque is off by the mass error: the arm sags off target."""
    exact = run(scenario1, "dynamic", t_final=30.0).report.summary.final.distance
    heavy = run(scenario1, "dynamic", t_final=30.0, stress=Stress(mass_scale=0.8)).report
    assert heavy.summary.final.distance > exact + 0.005


def _cells(scenario: Scenario) -> list[Cell]:
    return [
        own_cell(scenario, Stress(torque_limit=(limit, limit))) for limit in (300.0, 3000.0)
    ] + [own_cell(scenario, Stress(noise=(1e-4, 1e-3), seed=3))]


def test_the_dask_path_gives_the_results_of_the_local_pool(scenario2: Scenario) -> None:
    """The same runs on a LocalCluster started here and on a 2-process pool agree exactly."""
    import distributed

    from sim.studies.parallel import FREE_PORTS

    s = scenario2.with_variant("clearance")
    local = run_cells(s, _cells(s), 0.3, 0.01, workers=2, chunk=1)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, **FREE_PORTS) as c:
        remote = run_cells(s, _cells(s), 0.3, 0.01, scheduler=c.scheduler_address, chunk=1)
    assert remote == local
    assert [r.outcome for r in local] == ["contact", "saturated", "moving"]


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["--axis", "gravity"], "stress axis 'gravity' unknown"),
        (["--axis", "control_every", "--values", "1.5"], "whole numbers"),
        (["--values", "1,2"], "--values needs --axis"),
        (["--axis", "noise", "--values", "-1"], "noise"),
    ],
)
def test_a_bad_stress_sweep_is_one_line_and_exit_2(
    argv: list[str], named: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Unknown axes and values outside an axis's range are refused before any run."""
    assert main(["stress", "scenario1", *argv, "--out", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and named in err
    assert list(tmp_path.iterdir()) == []


def test_the_stress_command_writes_its_summary_and_plot(tmp_path: Path) -> None:
    """One short axis: JSON and PNG beside each other, outcome per value."""
    argv = [
        "stress",
        "scenario1",
        "--axis",
        "control_every",
        "--values",
        "1,4",
        "--t-final",
        "0.2",
    ]
    assert main([*argv, "--workers", "1", "--out", str(tmp_path), "--quiet"]) == 0
    stem = tmp_path / "scenario1-paper-lyapunov-stress-control_every1,4-t0.2s"
    assert Path(f"{stem}.json").exists()
    assert Path(f"{stem}.png").stat().st_size > 10_000
