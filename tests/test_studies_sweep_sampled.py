"""The sampled map: seeded starts over the joint box, shares with Wilson intervals."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from sim import Scenario
from sim.cli import main
from sim.studies.sweep import domain
from sim.studies.sweep.domain import MAX_DRAWS_PER_START, draw_starts, in_domain, joint_box
from sim.studies.sweep.sampled import wilson


@pytest.mark.parametrize(
    ("k", "n", "low", "high"),
    [(0, 10, 0.0, 0.277533), (5, 10, 0.236593, 0.763407), (10, 10, 0.722467, 1.0)],
)
def test_the_wilson_interval_has_its_closed_form_values(
    k: int, n: int, low: float, high: float
) -> None:
    """Against the closed form evaluated by hand at z = 1.96 (to 1e-6): never empty at
    0 and n, symmetric about 1/2."""
    assert wilson(k, n) == pytest.approx((low, high), abs=1e-6)


def test_the_wilson_interval_holds_the_share_and_narrows_with_more_runs() -> None:
    for k, n in ((3, 7), (30, 70), (300, 700)):
        low, high = wilson(k, n)
        assert low < k / n < high
    widths = [np.subtract(*wilson(3 * m, 7 * m)[::-1]) for m in (1, 10, 100)]
    assert widths[0] > widths[1] > widths[2] > 0
    # The z^2 terms fade as n grows: then the width falls as 1 / sqrt(n).
    assert widths[2] == pytest.approx(widths[1] / math.sqrt(10), rel=0.05)


def test_a_draw_is_seeded_inside_the_domain_and_uniform_over_the_box(scenario2: Scenario) -> None:
    c = scenario2.controller()
    a = draw_starts(scenario2, c, 200, seed=4)
    np.testing.assert_array_equal(a.q, draw_starts(scenario2, c, 200, seed=4).q)
    assert not np.array_equal(a.q, draw_starts(scenario2, c, 200, seed=5).q)
    assert len(a.q) == 200 and in_domain(scenario2, c, a.q).all()
    (low1, high1), (low2, high2) = joint_box(scenario2)
    assert (a.q[:, 0] > low1).all() and (a.q[:, 0] < high1).all()
    assert (a.q[:, 1] > low2).all() and (a.q[:, 1] < high2).all()
    assert 0 < a.acceptance < 1


def test_a_draw_stops_after_a_hundred_candidates_per_start(
    scenario2: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A domain that holds nothing: 100 N candidates drawn, none kept, no endless loop."""
    monkeypatch.setattr(domain, "in_domain", lambda _s, _c, q: np.zeros(len(q), dtype=bool))
    draw = draw_starts(scenario2, scenario2.controller(), 7, seed=0)
    assert len(draw.q) == 0 and draw.drawn == MAX_DRAWS_PER_START * 7


SAMPLE = ["sweep", "scenario2", "--sample", "12", "--t-final", "0.4"]


def test_a_sampled_map_reports_each_share_and_repeats_with_its_seed(tmp_path: Path) -> None:
    for folder in ("one", "two"):
        (tmp_path / folder).mkdir()
        assert main([*SAMPLE, "--out", str(tmp_path / folder)]) == 0
    name = "scenario2-paper-lyapunov-sample-t0.4s-n12.json"
    one = (tmp_path / "one" / name).read_bytes()
    assert one == (tmp_path / "two" / name).read_bytes()
    summary = json.loads(one)
    sample, found = summary["sample"], summary["kinematic"]
    assert sample["accepted"] == 12 and sample["drawn"] >= 12
    assert sample["acceptance_rate"] == pytest.approx(12 / sample["drawn"], abs=1e-6)
    assert sum(s["count"] for s in found.values()) == 12
    assert sum(s["share"] for s in found.values()) == pytest.approx(1.0, abs=1e-5)
    for s in found.values():
        assert s["wilson95"][0] <= s["share"] <= s["wilson95"][1]
    assert main([*SAMPLE, "--seed", "1", "--out", str(tmp_path / "one")]) == 0
    other = json.loads((tmp_path / "one" / name.replace("n12", "n12-seed1")).read_text())
    assert other["sample"]["seed"] == 1


def test_a_physics_sampled_map_runs_each_start_on_mujoco_too(tmp_path: Path) -> None:
    argv = ["sweep", "scenario2", "--sample", "3", "--t-final", "0.3", "--mode", "dynamic"]
    assert main([*argv, "--workers", "1", "--out", str(tmp_path)]) == 0
    name = "scenario2-paper-lyapunov-physics-sample-t0.3s-n3.json"
    summary = json.loads((tmp_path / name).read_text())
    assert summary["kind"] == "physics-sample"
    assert sum(s["count"] for s in summary["physics"].values()) == 3
    assert sum(summary["kinematic_to_physics"].values()) == 3 and summary["physics_errors"] == []


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--grid", "5"], "--grid cannot be given with it"),
        (["--only", "params"], "--only cannot be given with it"),
        (["--samples", "4"], "--samples cannot be given with it"),
        (["--workers", "13"], "--workers 13 is more than"),
    ],
)
def test_a_flag_the_sampled_map_does_not_use_is_one_line_and_exit_2(
    extra: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([*SAMPLE, *extra, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert list(tmp_path.iterdir()) == []
