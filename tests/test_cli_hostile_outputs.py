"""What the outputs say: default names that spell every value exactly, so that two
different results never share a file.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from sim.cli import main
from sim.cli.render import default_name
from sim.cli.sweep_maps import sweep_stem
from sim.outputs.video.options import RenderOptions
from sim.scenario import load_scenario
from sim.studies.compare import compare_stem
from sim.studies.stress import value_text
from sim.studies.sweep.options import SweepOptions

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
