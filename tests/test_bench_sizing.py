"""The sizing of the next scale: each map's steps, core-hours and cluster follow from
the costs the same run measured, and the command prints and writes them."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from sim import Scenario
from sim.studies.sweep.options import SweepOptions
from sim.studies.sweep.plan import map_plan


def test_the_sizing_command_sizes_each_map_from_the_costs_it_measured_and_prints_them(
    scenario2: Scenario,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """`--sizing --grid 12` with its measured maps made small (4 x 4, 0.05 s), a
    batch of 64 starts and 100 sampled starts sized: the grid's inside cells counted,
    steps = starts x mean steps a cell, core-hours = steps x the measured cost, the
    cluster the smallest that runs it in an hour at Dask's measured overhead; one line
    per sized map, and the JSON of the same figures."""
    from benchmarks import sizing
    from benchmarks.cli import main

    full, measured = sizing.bench_sizing, []

    def small(scenario: Scenario, **given: Any) -> sizing.SizingBench:
        sizes = {"sampled": 100, "sample_grid": 4, "kinematic_starts": 64, "t_final": 0.05}
        measured.append(full(scenario, **{**given, **sizes}))
        return measured[-1]

    monkeypatch.setattr(sizing, "bench_sizing", small)
    out = tmp_path / "sizing.json"
    argv = ["--sizing", "--grid", "12", "--workers", "1", "--json", str(out)]
    assert main(argv) == 0
    (r,) = measured
    s = scenario2.with_variant("clearance")
    assert r.grid == 12 and r.grid_inside == map_plan(s, SweepOptions(grid=12)).runs > 0
    assert r.sample_cells > 0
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
    printed = capsys.readouterr().out
    assert f"sized: the 12 x 12 grid has {r.grid_inside} cells inside D(V)" in printed
    assert printed.count(" Dask workers for one hour\n") == 5
    figures = json.loads(out.read_text())
    assert figures["grid"] == 12 and len(figures["sizes"]) == 5
