"""The benchmarks measure what they say: the replays retrace the closed loop."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from benchmarks.physics import bench_dynamic
from sim import Scenario


@pytest.mark.parametrize("variant", ["clearance", "paper"])
def test_the_dynamic_benchmark_replays_the_closed_loop_and_times_every_part(
    scenario2: Scenario, variant: str
) -> None:
    """Both bare loops retrace the closed loop (else it raises); every figure is > 0,
    the run's set-up (a run of one step) less than the whole run."""
    result = bench_dynamic(scenario2.with_variant(variant), t_final=2.0, repeats=1)
    assert result.steps == 2000
    assert result.contact_steps == (341 if variant == "paper" else 0)
    assert set(result.us_per_step) == {
        "bare_mj_step",
        "bare_mj_step_compiled",
        "closed_loop",
        "closed_loop_setup",
        "closed_loop_python",
        "control_law",
        "control_law_call",
        "mj_inverse",
        "control_law_batch",
    }
    assert all(v > 0 for v in result.us_per_step.values())
    assert result.us_per_step["closed_loop_setup"] < result.us_per_step["closed_loop"]


@pytest.mark.parametrize(
    ("name", "grid", "early"), [("scenario2", 8, True), ("scenario3", 6, False)]
)
def test_the_batch_way_takes_the_physics_maps_steps(name: str, grid: int, early: bool) -> None:
    """`mujoco.batch.Batch` with tau = M u + bias (M from MuJoCo's compressed rows, any
    number of links) stops each start where the compiled loop does: the same physics
    steps in all, on a small map (of two links, with early stops; of three, whose
    cells all run to the end)."""
    from benchmarks.batch_way import batch_way
    from sim import load_scenario
    from sim.studies.sweep.options import SweepOptions
    from sim.studies.sweep.physics import physics_map
    from sim.studies.sweep.plan import map_plan

    s = load_scenario(name).with_variant("clearance")
    plan = map_plan(s, SweepOptions(grid=grid, t_final=0.5, tolerance=0.01))
    m = physics_map(plan, workers=1)
    other = batch_way(s, plan.starts, 0.5, threads=1)
    steps = [r.steps for r in m.runs]
    assert (min(steps) < 500, max(steps)) == (early, 500)
    assert other.steps == sum(steps)


@pytest.mark.parametrize(("name", "rows"), [("scenario2", [10, 14]), ("scenario3", [16, 22])])
def test_the_laws_benchmark_times_both_laws_on_the_physics_loop_and_their_maps(
    name: str, rows: list[int]
) -> None:
    """`--laws` on a short run, of two links and of three: every variant timed, its QPs,
    without and with torque rows (one a joint more), get DAQP's answers from the
    compiled solver to 1e-9, both laws' loops are timed on arms of 3 and 5 links, and
    both laws map the same cells, every run's outcome counted."""
    from benchmarks.physics import bench_laws
    from sim import load_scenario

    r = bench_laws(
        load_scenario(name).with_variant("clearance"),
        t_final=0.2,
        repeats=1,
        grid=4,
        map_t_final=0.05,
        workers=1,
    )
    assert r.steps == 200 and all(v > 0 for v in r.us_per_step.values())
    assert set(r.us_per_step) == {
        "lyapunov_compiled",
        "lyapunov_python",
        "cbf",
        "cbf_500_N_m",
        "cbf_python",
        "cbf_python_500_N_m",
        "lyapunov_law_compiled",
        "cbf_law_compiled",
        "cbf_law_compiled_500_N_m",
        "cbf_command",
        "mj_dynamics",
    }
    assert [qp.torque_limit for qp in r.qp_solvers] == [None, 500.0]
    assert [qp.rows for qp in r.qp_solvers] == rows
    for qp in r.qp_solvers:
        assert qp.qps > 0 and qp.max_distance_to_daqp["compiled"] <= 1e-9
    assert sorted(r.links) == ["3", "5"]
    for links, loops in r.links.items():
        assert str(loops.joints) == links and loops.steps == 200
        assert set(loops.us_per_step) == {"lyapunov_compiled", "cbf", "cbf_500_N_m"}
    m = r.maps
    assert m.cells > 0 and set(m.counts) == set(m.steps) == {"lyapunov", "cbf"}
    for law, counts in m.counts.items():
        assert sum(counts.values()) == m.cells and 0 < m.steps[law] <= 51 * m.cells


def test_the_laws_benchmark_prints_the_cbf_targets_of_the_loop_and_the_map(
    scenario2: Scenario, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """`--laws` (on a run of 0.2 s and a map of 0.05 s): a verdict line for the CBF
    law's closed loop with no torque limit and at 500 N m, on two links and on five, and
    for its physics map."""
    from benchmarks import physics
    from benchmarks.cli import main

    short = physics.bench_laws

    def shorter(s: Scenario, **map_args: Any) -> Any:
        return short(s, t_final=0.2, repeats=1, **{**map_args, "map_t_final": 0.05})

    monkeypatch.setattr(physics, "bench_laws", shorter)
    assert main(["scenario2", "--laws", "--grid", "4", "--workers", "1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split(":")[0] for line in lines if line.startswith("target")] == [
        "target CBF law's closed loop over the paper's, no torque rows",
        "target CBF law's closed loop over the paper's, torque rows at 500 N m",
        "target the same, 5 links, no torque rows",
        "target the same, 5 links, torque rows at 500 N m",
        "target CBF law's physics map over the paper's",
    ]
    assert any(line.startswith("physics maps, 4 x 4, ") for line in lines)


@pytest.mark.parametrize(
    ("value", "line"),
    [
        (1.2, "target closed loop, paper: at most 1.3x bare: met (1.2x bare)"),
        (2.6, "target closed loop, paper: at most 1.3x bare: MISSED by 100 % (2.6x bare)"),
    ],
)
def test_a_target_says_met_or_by_how_much_it_missed(value: float, line: str) -> None:
    from benchmarks.targets import TARGETS

    assert TARGETS["closed_loop_paper"].verdict(value) == line


def test_the_map_benchmark_prints_its_targets_and_writes_its_figures(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`--map` on 20 states and a sample of 2: four target lines, the JSON, with
    the sample's cost with a user's own avoidance functions."""
    from benchmarks.cli import main

    out = tmp_path / "map.json"
    argv = ["scenario2", "--map", "--points", "20", "--sample", "2", "--json", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out.splitlines()
    assert [line.split(":")[0] for line in printed if line.startswith("target")] == [
        "target 10,000-start map",
        "target speed-up over same-tolerance LSODA",
        "target the same, like for like",
        "target outcome agreement",
    ]
    figures = json.loads(out.read_text())
    assert figures["sample"]["points"] == figures["users_functions"]["points"] == 2
    assert figures["users_functions"]["outcomes_equal"] is True


@pytest.mark.parametrize(
    "argv",
    [
        ["--avoidance", "clearance"],
        ["--map", "--physics-map"],
        ["--physics-map", "--grid", "3", "--workers", "1000"],
        ["--sizing", "--grid", "1001"],
        ["--sizing", "--t-final", "1e9"],
        ["--sizing", "--workers", "1000"],
        ["--sizing", "--t-final", "0.0004"],
        ["--laws", "--grid", "100000"],
        ["--laws", "--t-final", "0.0004"],
        ["--physics-map", "--t-final", "2e4"],
        ["scenario1", "--kernels"],
        ["--kernels", "--t-final", "1"],
    ],
)
def test_a_benchmark_flag_it_does_not_use_is_one_line_and_exit_2(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    from benchmarks.cli import main

    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: "), err


def test_the_kernels_benchmark_times_each_law_from_a_file_and_prints_its_targets(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """`--kernels` on runs of 0.2 s (its start-up figures, two command-line runs of
    its own, replaced): every case ran to its end, and a verdict line for each target."""
    from benchmarks import kernels
    from benchmarks.cli import main
    from benchmarks.results import StartupBench

    short = kernels.bench_kernels
    monkeypatch.setattr(kernels, "bench_startup", lambda: StartupBench("run", 3.0, 1.0))
    monkeypatch.setattr(kernels, "bench_kernels", lambda: short(t_final=0.2, repeats=1))
    assert main(["--kernels", "--json", str(tmp_path / "k.json")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split(":")[0] for line in lines if line.startswith("target")] == [
        "target the paper's law as a file kernel over the built-in",
        "target the compiled joint PD from a file over the paper's law",
        "target what the first dynamic run compiles (cold - warm)",
    ]
    figures = json.loads((tmp_path / "k.json").read_text())
    assert set(figures["steps"].values()) == {200}  # every run to its end, dt = 1 ms
    # net of a one-step run's set-up, 200 steps are within the noise of the set-up: a
    # figure can come out below zero, so only its being measured is asserted here
    assert all(math.isfinite(us) for us in figures["us_per_step"].values())
