"""Reproducibility, reruns from reports, and a fuzz test of the scenario loader."""

from __future__ import annotations

import copy
import functools
import json
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sim import SimError, run
from sim.cli import main
from sim.folders import MODELS_DIR
from sim.json_document import json_object
from sim.scenario import parse_scenario

SCENARIO2 = tomllib.loads((MODELS_DIR / "scenario2.toml").read_text())
SOURCE = MODELS_DIR / "fuzzed.toml"


@pytest.mark.parametrize(
    "argv", [["scenario2", "--t-final", "5"], ["scenario2", "--mode", "dynamic", "--t-final", "1"]]
)
def test_the_same_command_twice_writes_byte_identical_json_and_csv(
    argv: list[str], tmp_path: Path
) -> None:
    """No wall-clock value and no unseeded randomness reach the numeric outputs."""
    outputs = []
    for k in range(2):
        report, trajectory = tmp_path / f"r{k}.json", tmp_path / f"t{k}.csv"
        assert main(["run", *argv, "--json", str(report), "--trajectory", str(trajectory)]) == 0
        outputs.append((report.read_bytes(), trajectory.read_bytes()))
    assert outputs[0] == outputs[1]


def test_a_report_records_what_reproduces_it(tmp_path: Path) -> None:
    """Versions, settings and the full resolved scenario are in every report."""
    report_path = tmp_path / "r.json"
    assert main(["run", "scenario1", "--t-final", "1", "--json", str(report_path)]) == 0
    report = json.loads(report_path.read_text())
    assert set(report["versions"]) == {"project", "mujoco", "numpy", "scipy"}
    assert report["settings"]["mode"] == "kinematic"
    assert report["scenario_resolved"]["beta"] == {"singular_zero": 0.01, "singular_pi": 0.01}
    assert len(report["model_sha256"]) == 64


def test_a_rerun_from_the_report_alone_gives_the_same_numbers(tmp_path: Path) -> None:
    """`run --from-report` repeats a dynamic clearance run to the last digit."""
    first, second = tmp_path / "a.json", tmp_path / "b.json"
    argv = ["run", "scenario2", "--mode", "dynamic", "--avoidance", "clearance", "--t-final", "1"]
    assert main([*argv, "--json", str(first)]) == 0
    assert main(["run", "--from-report", str(first), "--json", str(second)]) == 0
    assert first.read_bytes() == second.read_bytes()


@pytest.mark.parametrize(
    ("content", "named"),
    [("{", "not valid JSON"), ("[1, 2]", "not a run report"), ('{"mode": "x"}', "missing")],
)
def test_a_bad_report_to_rerun_gets_one_line_and_exit_2(
    content: str, named: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--from-report with a file that is not a run report: one line, exit code 2."""
    path = tmp_path / "bad.json"
    path.write_text(content)
    assert main(["run", "--from-report", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and named in err


def _paths(document: dict[str, Any], prefix: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    found = []
    for key, value in document.items():
        found.append((*prefix, key))
        if isinstance(value, dict):
            found += _paths(value, (*prefix, key))
    return found


PATHS = _paths(SCENARIO2)
VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-10, max_value=10),
    st.text(max_size=5),
    st.booleans(),
    st.lists(st.floats(min_value=-400, max_value=400), max_size=3),
    st.dictionaries(st.text(max_size=4), st.floats(), max_size=2),
)
MUTATION = st.tuples(st.sampled_from(PATHS), st.sampled_from(["set", "delete", "rename"]), VALUES)


def _mutate(document: dict[str, Any], path: tuple[str, ...], how: str, value: Any) -> None:
    parent = document
    for key in path[:-1]:
        parent = parent[key]
    if how == "set":
        parent[path[-1]] = value
    elif how == "delete":
        del parent[path[-1]]
    else:
        parent[path[-1] + "x"] = parent.pop(path[-1])


def _mutated(
    original: dict[str, Any], mutations: list[tuple[tuple[str, ...], str, Any]]
) -> dict[str, Any]:
    """A copy of `original` with each mutation applied where its parent still exists."""
    document = copy.deepcopy(original)
    for path, how, value in mutations:
        try:
            _mutate(document, path, how, value)
        except (KeyError, TypeError, AttributeError):
            pass  # an earlier mutation removed or replaced the parent table
    return document


# derandomize: the same 80 cases on every run, so that CI cannot fail by luck.
@settings(
    max_examples=80,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(st.lists(MUTATION, min_size=1, max_size=3))
def test_a_mutated_scenario_is_refused_cleanly_or_runs_without_nan(
    mutations: list[tuple[tuple[str, ...], str, Any]],
) -> None:
    """Only SimError ever escapes the loader; what it accepts integrates without NaN."""
    document = _mutated(SCENARIO2, mutations)
    try:
        scenario = parse_scenario(document, SOURCE)
    except SimError as err:
        assert "\n" not in str(err)
        return
    result = run(scenario, "kinematic", t_final=0.3)
    tr = result.trajectory
    assert np.all(np.isfinite(tr.p)) and np.all(np.isfinite(tr.V))
    assert math.isfinite(result.report.summary.final.distance)


@functools.cache
def _report() -> dict[str, Any]:
    """A real run report: a short dynamic run of scenario 1, as `--json` writes it. Made
    when first drawn from, not when the module is collected (on a cold cache the run
    compiles the physics loop, in every xdist worker at once)."""
    from sim.scenario import load_scenario

    return json_object(run(load_scenario("scenario1"), "dynamic", t_final=0.05).report)


def _report_mutation() -> st.SearchStrategy[tuple[tuple[str, ...], str, Any]]:
    paths = [p for p in _paths(_report()) if p[0] in ("settings", "scenario_resolved", "source")]
    return st.tuples(st.sampled_from(paths), st.sampled_from(["set", "delete", "rename"]), VALUES)


REPORT_MUTATION = st.deferred(_report_mutation)


@settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(st.lists(REPORT_MUTATION, min_size=1, max_size=3))
def test_a_mutated_report_is_refused_cleanly_or_reruns(
    mutations: list[tuple[tuple[str, ...], str, Any]],
) -> None:
    """--from-report of a hand-edited report: only SimError escapes, in one line."""
    from sim.runner import rerun

    document = _mutated(_report(), mutations)
    try:
        result = rerun(document)
    except SimError as err:
        assert "\n" not in str(err)
        return
    assert np.all(np.isfinite(result.trajectory.q))


def test_non_finite_numbers_are_written_as_null_with_the_reason_beside() -> None:
    """Reports are standard JSON: inf and nan become null, their value in `_non_finite`."""
    from sim.outputs.files import strict_json

    document = {"V": {"initial": math.inf, "final": 1.0}, "torque": [1.0, math.nan]}
    clean = strict_json(document)
    assert clean == {
        "V": {"initial": None, "initial_non_finite": "inf", "final": 1.0},
        "torque": [1.0, None],
        "torque_non_finite": {"1": "nan"},
    }
    json.dumps(clean, allow_nan=False)


def _strict(text: str) -> Any:
    def refuse(constant: str) -> None:
        raise ValueError(f"non-standard JSON constant {constant}")

    return json.loads(text, parse_constant=refuse)


def test_every_committed_report_is_standard_json() -> None:
    """Each JSON file in renders/ parses with a strict parser (no NaN, no Infinity)."""
    files = sorted((MODELS_DIR.parent / "renders").glob("*.json"))
    assert files
    for path in files:
        _strict(path.read_text())


def test_numpy_warnings_inside_a_command_stay_off_stderr(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A command whose arrays divide by zero (a start leaving D(V)) prints no warning."""
    import warnings

    import sim.cli.figure

    def divides_by_zero(_args: object) -> int:
        np.array([1.0]) / np.array([0.0])
        np.log(np.array([-1.0]))
        return 0

    monkeypatch.setattr(sim.cli.figure, "main", divides_by_zero)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")  # what would show without the command's filter
        assert main(["figure", "scenario1"]) == 0
    assert [str(w.message) for w in caught] == []
    assert capsys.readouterr().err == ""


def test_an_output_that_cannot_be_replaced_is_one_line_and_keeps_the_old_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """os.replace refused (a read-only target, as root cannot make here): exit 2, old file."""
    import sim.outputs.files

    out = tmp_path / "r.json"
    out.write_text("the previous report")

    def refuse(_src: object, _dst: object) -> None:
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(sim.outputs.files.os, "replace", refuse)
    assert main(["run", "scenario1", "--t-final", "0.5", "--json", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot be written: Permission denied" in err, err
    assert out.read_text() == "the previous report"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]
