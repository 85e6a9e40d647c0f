"""Choosing the control law: the scenario file's [law], --law, and where either runs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sim import Scenario
from sim.cli import main
from sim.folders import MODELS_DIR
from sim.json_document import json_value
from sim.scenario import parse_scenario


def test_a_report_says_which_law_ran_with_its_parameters(tmp_path: Path) -> None:
    """run --law cbf: the report's law is cbf with the file's gains; without, lyapunov."""
    for law, expected in (("cbf", "cbf"), (None, "lyapunov")):
        out = tmp_path / f"{law}.json"
        argv = ["run", "scenario2", "--mode", "dynamic", "--t-final", "0.2", "--json", str(out)]
        assert main(argv + (["--law", law] if law else [])) == 0
        report = json.loads(out.read_text())
        assert report["law"]["name"] == expected
        assert report["scenario_resolved"]["law"]["name"] == expected
    assert report["law"] == {"name": "lyapunov", "alpha": [100.0, 100.0]}
    cbf = json.loads((tmp_path / "cbf.json").read_text())["law"]
    assert cbf == {"name": "cbf", "kp": [10.0, 10.0], "kd": [30.0, 30.0], "k0": 25.0, "k1": 10.0}


def test_the_resolved_scenario_keeps_the_law_and_its_gains(scenario2: Scenario) -> None:
    """What a worker rebuilds from `resolved()` runs the same law with the same gains."""
    s = scenario2.with_law("cbf")
    again = parse_scenario(s.resolved(), MODELS_DIR / "scenario2.toml")
    assert again == s and again.control_law() == s.control_law()


@pytest.mark.parametrize(
    ("law_table", "named"),
    [
        ('[law]\nname = "pid"\n', "law.name must be one of"),
        ("[law.cbf]\nkp = [1.0, 1.0]\nkd = [1.0, 1.0]\nk0 = 100.0\nk1 = 1.0\n", "k1^2 >= 4 k0"),
        ("[law.cbf]\nkp = [1.0, 1.0]\nkd = [1.0, 1.0]\nk0 = 1.0\nk1 = 3.0\nk2 = 1.0\n", "k2"),
        ('[law.cbf]\nkd = "fast"\n', "law.cbf.kd must be a list of 2 numbers"),
        ("[law.cbf]\nk0 = true\n", "law.cbf.k0 must be a number"),
        ('[law]\nname = "cbf"\n[law.params]\nk = 1.0\n', "law.params is for a law from a file"),
        ("[law.cbf]\nkp = [-1.0, 1.0]\nkd = [1.0, 1.0]\nk0 = 1.0\nk1 = 3.0\n", "kp"),
    ],
)
def test_a_bad_law_table_is_one_line_and_exit_2(
    law_table: str, named: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """An unknown law, gains whose barrier overshoots, an unknown key, a value of the
    wrong kind, a user law's table beside a built-in law (a key left out takes the
    law's default)."""
    text = (MODELS_DIR / "scenario1.toml").read_text()
    text = text[: text.index("[law]")] + law_table
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["run", str(path), "--mode", "dynamic", "--t-final", "0.1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and named in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_a_cbf_map_is_integrated_start_by_start_and_judged(scenario2: Scenario) -> None:
    """The filter's kinematic map: each inside cell an outcome, the same on 1 and 2
    workers, no start crossing a barrier, and the summary naming the law and the rule."""
    from sim.studies.sweep.options import SweepOptions
    from sim.studies.sweep.plan import map_plan
    from sim.studies.sweep.roa import roa_map, roa_summary

    s = scenario2.with_variant("clearance").with_law("cbf")
    options = SweepOptions(grid=6, t_final=3.0)
    one, two = roa_map(map_plan(s, options)), roa_map(map_plan(s, options), workers=2)
    assert json_value(roa_summary(one)) == json_value(roa_summary(two))
    summary = roa_summary(one)
    assert sum(summary.counts.values()) == int(one.plan.inside.sum()) > 0
    assert summary.counts["crossed"] == 0 and summary.header.subject.law["name"] == "cbf"
    assert summary.header.solver.method == "LSODA"
    assert "one start at a time" in summary.header.criteria.judged


def test_the_parameter_sweeps_refuse_the_cbf_law(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """They vary the paper's alpha and beta: with --law cbf, one line, exit 2."""
    argv = ["sweep", "scenario2", "--law", "cbf", "--only", "params", "--out", str(tmp_path)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--law cbf maps only" in err, err
    assert list(tmp_path.iterdir()) == []


def test_the_filters_outputs_never_take_the_papers_file_names(tmp_path: Path) -> None:
    """stress --law cbf writes NAME-VARIANT-cbf-stress-*, beside the paper's names."""
    argv = ["stress", "scenario1", "--axis", "control_every", "--values", "1"]
    argv += ["--t-final", "0.1", "--workers", "1", "--quiet", "--out", str(tmp_path)]
    assert main([*argv, "--law", "cbf"]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    stem = "scenario1-paper-cbf-stress-control_every1-t0.1s"
    assert names == [f"{stem}.json", f"{stem}.png"]
    assert json.loads((tmp_path / names[0]).read_text())["law"]["name"] == "cbf"
