"""The sizing of the next scale: each map's steps, core-hours and cluster follow from
the costs the same run measured, and the command prints and writes them."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from sim import Scenario
from sim.studies.sweep.roa import roa_grid


def test_each_map_is_sized_from_the_costs_measured_in_the_same_run(scenario2: Scenario) -> None:
    """Small measured maps (4 x 4, 0.05 s) and a batch of 64 starts, a 12 x 12 grid and
    100 sampled starts sized: the grid's inside cells counted, steps = starts x mean
    steps a cell, core-hours = steps x the measured cost, the cluster the smallest that
    runs it in an hour at Dask's measured overhead."""
    from sim.bench.sizing import bench_sizing

    s = scenario2.with_variant("clearance")
    r = bench_sizing(
        s, grid=12, sampled=100, sample_grid=4, kinematic_starts=64, t_final=0.05, workers=1
    )
    assert r.grid_inside == int(roa_grid(s, 12)[2].sum()) > 0 and r.sample_cells > 0
    assert all(0 < steps <= 51 for steps in r.steps_per_cell.values())
    assert r.dask_over_local > 0 and r.kinematic_core_ms_per_start > 0
    assert [(m.map, m.law, m.layout, m.starts) for m in r.sizes] == [
        ("physics", "lyapunov", "grid", r.grid_inside),
        ("physics", "cbf", "grid", r.grid_inside),
        ("physics", "lyapunov", "sampled", 100),
        ("physics", "cbf", "sampled", 100),
        ("kinematic", "lyapunov", "sampled", 100),
    ]
    for m in r.sizes:
        if m.steps is None:
            seconds = m.starts * r.kinematic_core_ms_per_start * 1e-3
        else:
            assert m.steps == pytest.approx(m.starts * r.steps_per_cell[m.law], rel=1e-12)
            seconds = m.steps * r.core_us_per_step[m.law] * 1e-6
        assert m.core_hours == pytest.approx(seconds / 3600, rel=1e-12)
        assert m.cores_for_one_hour == max(1, math.ceil(m.core_hours * r.dask_over_local))


def test_the_sizing_command_prints_every_map_and_writes_its_figures(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """`bench --sizing` (its measured maps made small): one line per sized map, and the
    JSON with the measured costs and the sizes."""
    from sim.bench import sizing
    from sim.cli import main

    full = sizing.bench_sizing

    def small(scenario: Scenario, **given: object) -> sizing.SizingBench:
        return full(scenario, sample_grid=3, kinematic_starts=16, **{**given, "t_final": 0.02})

    monkeypatch.setattr(sizing, "bench_sizing", small)
    out = tmp_path / "sizing.json"
    argv = ["bench", "--sizing", "--grid", "30", "--workers", "1", "--json", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "sized: the 30 x 30 grid has " in printed
    assert printed.count(" Dask workers for one hour\n") == 5
    figures = json.loads(out.read_text())
    assert figures["grid"] == 30 and len(figures["sizes"]) == 5
