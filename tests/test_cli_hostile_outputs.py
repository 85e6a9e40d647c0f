"""Outputs no input can make meaningless: an arm that MuJoCo could never start and a
report whose torque limits are not one per joint are refused as they are read (exit 2,
one line on stderr, nothing written); default names spell every value exactly, so that
two different results never share a file; a sampled map prints each outcome's count
and never rounds a share or bound of a few runs to 0 % or 100 %, and its JSON lists
the start and stop of every run that did not reach.
"""

from __future__ import annotations

import functools
import json
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from helpers import Setup, assert_refused, filled
from sim.cli import main
from sim.cli.render import default_name
from sim.cli.sweep_maps import sample_line, sweep_stem
from sim.outputs.video.options import RenderOptions
from sim.scenario import load_scenario
from sim.studies.model_comparison_files import compare_stem
from sim.studies.stress_ladder import value_text
from sim.studies.sweep import sampled
from sim.studies.sweep.domain import Draw
from sim.studies.sweep.options import SweepOptions
from sim.studies.sweep.sampled import Share

SCENARIO2 = load_scenario("scenario2")
BIG = 2**64  # %g writes it and the next whole number alike: 1.84467e+19

# where the name comes from -> (the name of a value, two values %g writes alike)
NAMED: dict[str, tuple[Callable[[float], str], float, float]] = {
    "the map's end time": (
        lambda t: sweep_stem(SCENARIO2, SweepOptions(t_final=t), "roa"),
        1.0000001,
        1.0000002,
    ),
    "the parameter sweeps' seed": (
        lambda s: sweep_stem(SCENARIO2, SweepOptions(seed=int(s)), "params"),
        BIG,
        BIG + 1,
    ),
    "a comparison's end time": (lambda t: compare_stem(SCENARIO2, t), 30.0000001, 30.0000002),
    "a video's speed": (
        lambda v: default_name(SCENARIO2, RenderOptions(speed=v), ()),
        0.5000001,
        0.5000002,
    ),
    "a video's torque limit": (
        lambda v: default_name(SCENARIO2, RenderOptions(torque_limit=(v, v)), ()),
        2000.0001,
        2000.0002,
    ),
    "a stress axis's value": (value_text, 1.0000001e-5, 1.0000002e-5),
}


@pytest.mark.parametrize("where", NAMED)
def test_values_that_differ_past_six_digits_get_different_default_names(where: str) -> None:
    name, a, b = NAMED[where]
    assert name(a) != name(b)


@pytest.mark.parametrize(
    "given",
    [
        (["--sample", "2", "--t-final", "0.1", "--seed"], str(BIG), str(BIG + 1)),
        (["--only", "roa", "--grid", "2", "--t-final"], "0.1000001", "0.1000002"),
    ],
    ids=["the sampled map's seed", "the map's end time"],
)
def test_two_sweeps_that_differ_past_six_digits_write_two_files(
    given: tuple[list[str], str, str], tmp_path: Path
) -> None:
    flags, a, b = given
    for value in (a, b):
        assert main(["sweep", "scenario2", *flags, value, "--out", str(tmp_path)]) == 0
    assert len(list(tmp_path.glob("*.json"))) == 2


def test_values_that_g_writes_exactly_keep_its_spelling() -> None:
    """The committed outputs' names: `1e-05`, not `1.0000000000000001e-05`."""
    assert [value_text(v) for v in (0, 1e-5, 1e-4, 20000)] == ["0", "1e-05", "0.0001", "20000"]


def arm(lengths: list[float], radius: str = "") -> Setup:
    """DIR/s.toml: a generated arm of `lengths` at rest, its radius line if given."""
    n = len(lengths)
    text = (
        f'name = "s"\n[arm]\nlengths = {lengths}\n{radius}\n[target]\nx = 1.0\ny = 1.0\n'
        f"[initial]\ntheta_deg = {[10.0] * n}\n[gains]\nalpha = {[1.0] * n}\n"
    )
    return lambda d: (d / "s.toml").write_text(text)


@functools.cache
def _report() -> str:
    """A short dynamic run of scenario 1 under a torque limit, made once."""
    with tempfile.TemporaryDirectory() as d:
        argv = ["run", "scenario1", "--mode", "dynamic", "--t-final", "0.05"]
        assert main([*argv, "--torque-limit", "100", "--json", f"{d}/r.json"]) == 0
        return Path(d, "r.json").read_text()


def limit_in_report(limit: list[float]) -> Setup:
    """DIR/r.json: `_report` with its stored torque limit replaced by `limit`."""

    def make(d: Path) -> None:
        document = json.loads(_report())
        document["settings"]["stress"]["torque_limit"] = limit
        (d / "r.json").write_text(json.dumps(document))

    return make


TWELVE = arm([0.5] * 12)
THICK = arm([4.0, 4.0], "radius = 0.12")
INSIDE = "radius 0.02 m reaches 0.003333 m into the shoulder housing"
FROM_REPORT = ["run", "--from-report", "{dir}/r.json"]
LIMIT = "report field 'settings.stress.torque_limit'"

# case -> (set-up, argv with {dir}, what the line names)
REFUSED: dict[str, tuple[Setup, list[str], str]] = {
    "twelve links of 0.5 m, a dynamic run": (
        TWELVE,
        ["run", "{dir}/s.toml", "--mode", "dynamic"],
        INSIDE,
    ),
    "twelve links of 0.5 m, a physics map": (
        TWELVE,
        ["sweep", "{dir}/s.toml", "--mode", "dynamic", "--grid", "2", "--out", "{dir}"],
        "or a link 1 longer than 30 radii (0.6 m)",
    ),
    "a radius no link 1 clears, a kinematic run": (THICK, ["run", "{dir}/s.toml"], "(0.1 m)"),
    "a radius no link 1 clears, a figure": (
        THICK,
        ["figure", "{dir}/s.toml", "--out", "{dir}/f.png"],
        "below 0.2 housing radii",
    ),
    "a report's one torque limit for two joints": (
        limit_in_report([100.0]),
        FROM_REPORT,
        f"{LIMIT}: got [100.0]; allowed: 2 numbers",
    ),
    "a report's three torque limits for two joints": (
        limit_in_report([100.0] * 3),
        FROM_REPORT,
        LIMIT,
    ),
    "a video's three torque limits for two joints": (
        lambda _d: None,
        ["render", "scenario2", "--torque-limit", "1,2,3", "--out", "{dir}/v.mp4"],
        "torque limit has 3 values for an arm of 2 joints",
    ),
    "a stress axis's three torque limits for two joints": (
        lambda _d: None,
        ["stress", "scenario2", "--axis", "torque_limit", "--values", "1:2:3", "--out", "{dir}"],
        "for an arm of 2 joints",
    ),
}


@pytest.mark.parametrize("case", REFUSED)
def test_an_arm_mujoco_cannot_start_or_a_limit_not_one_per_joint_is_one_line(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    setup, argv, named = REFUSED[case]
    setup(tmp_path)
    assert_refused(filled(argv, tmp_path), tmp_path, capsys, 2, named)


def test_a_sample_with_few_misses_prints_their_counts_and_bounds_off_0_and_100_percent() -> None:
    """The large sample's 99,996 reached, 2 crossed and 2 failed of 100,000."""
    found = {o: Share.of(k, 100_000) for o, k in (("reached", 99_996), ("crossed", 2))}
    draw = Draw(np.zeros((100_000, 2)), 100_000, 200_000, 1)
    line = sample_line(SCENARIO2, draw, "kinematic", found)
    assert "reached 99996 (99.996% [99.99%, 99.998%]), crossed 2 (0.002% [0.001%, 0.01%])" in line


def test_a_sampled_map_lists_the_start_and_stop_of_each_run_that_did_not_reach(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Too short to reach: every run listed, up to the limit, the rest counted."""
    monkeypatch.setattr(sampled, "LISTED", 2)
    argv = ["sweep", "scenario2", "--sample", "3", "--t-final", "0.05", "--mode", "dynamic"]
    assert main([*argv, "--workers", "1", "--out", str(tmp_path)]) == 0
    summary = json.loads(next(tmp_path.glob("*.json")).read_text())
    kinematic, physics = summary["kinematic_not_reached"], summary["physics_not_reached"]
    for listed in (kinematic, physics):
        assert [r["start"] for r in listed["runs"]] == [0, 1] and listed["more"] == 1
        assert all(r["outcome"] == "moving" for r in listed["runs"])
    assert [r["q0"] for r in kinematic["runs"]] == [r["q0"] for r in physics["runs"]]
    assert kinematic["runs"][0]["t_end"] == 0.05 and "final_distance" in physics["runs"][0]
