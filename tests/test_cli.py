"""The command line: summaries, outputs, and one clear line for every bad input."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from sim.cli import main
from sim.folders import MODELS_DIR

# Scenario 2 starting at FK(theta), so that an edit of theta is not caught as a bad ee.
SCENARIO2 = "\n".join(
    line
    for line in (MODELS_DIR / "scenario2.toml").read_text().splitlines()
    if not line.startswith("ee = ")
)


SCENARIO1 = (MODELS_DIR / "scenario1.toml").read_text()


def scenario_file(tmp_path: Path, old: str, new: str) -> str:
    """Scenario 2 (or 1, if only it has `old`) with one edit."""
    base = SCENARIO2 if old in SCENARIO2 else SCENARIO1
    assert old in base, old
    path = tmp_path / "edited.toml"
    path.write_text(base.replace(old, new, 1))
    return str(path)


BAD_SCENARIOS = {
    "theta2 = 0 (singular)": (
        "theta_deg = [70.0, -120.0]",
        "theta_deg = [62.0, 0.0]",
        "singular_zero",
    ),
    "theta2 = -180 (singular)": (
        "theta_deg = [90.0, 120.0]",
        "theta_deg = [90.0, -180.0]",
        "singular_pi",
    ),
    "end-effector outside": (
        "theta_deg = [70.0, -120.0]",
        "theta_deg = [20.0, -10.0]",
        "end-effector",
    ),
    "elbow outside": ("theta_deg = [70.0, -120.0]", "theta_deg = [95.0, -120.0]", "elbow"),
    "target out of reach": ("x = 2.2\ny = 5.2", "x = 5.2\ny = 5.2", "target"),
    "target in the wall margin": ("x = 2.2\ny = 5.2", "x = 2.2\ny = 5.6", "target"),
    "beta zero": ("ee_floor = 10.0", "ee_floor = 0.0", "beta.ee_floor"),
    "beta negative": ("ee_roof = 1.0", "ee_roof = -1.0", "beta.ee_roof"),
    "alpha negative": ("alpha = [100.0, 100.0]", "alpha = [100.0, -1.0]", "gains.alpha[1]"),
    "NaN in the target": ("x = 2.2", "x = nan", "target.x"),
    "infinity in a length": ("l1 = 3.0", "l1 = inf", "arm.l1"),
    "a typo in a key": ("ee_roof = 1.0", "ee_rooof = 1.0", "did you mean 'ee_roof'"),
    "an unknown table": ("[physics]", "[physic]", "did you mean 'physics'"),
    "ee far from FK": ("[gains]", "ee = [2.5, 0.52]\n[gains]", "initial.ee"),
    "length differs from the model": ("l1 = 3.0", "l1 = 2.5", "arm.l1"),
    "wrong type": ("a = 3.2", 'a = "wide"', "rectangle.a"),
    "missing field": ("theta_deg = [70.0, -120.0]", "", "initial.theta_deg"),
    "malformed TOML": ("[target]", "[target", "not valid TOML"),
    "model file missing": ('model = "arm.xml"', 'model = "no-such.xml"', "no-such.xml"),
    "dt zero": ("dt = 0.001", "dt = 0.0", "physics.dt"),
    "a name that leaves renders/": ('name = "scenario2"', 'name = "../escaped"', "name"),
}


@pytest.mark.parametrize("case", list(BAD_SCENARIOS), ids=list(BAD_SCENARIOS))
def test_a_bad_scenario_file_gets_one_line_exit_2_and_no_output(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Each bad field: exit code 2, one line naming it, nothing written."""
    old, new, named = BAD_SCENARIOS[case]
    path = scenario_file(tmp_path, old, new)
    out = tmp_path / "out"
    out.mkdir()
    code = main(["run", path, "--json", str(out / "r.json"), "--trajectory", str(out / "t.csv")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("error: "), err
    assert named in err, err
    assert list(out.iterdir()) == []


BAD_ARGUMENTS = {
    "unknown scenario": (["run", "scenario4"], "unknown scenario 'scenario4'"),
    "missing file": (["run", "nowhere.toml"], "not found"),
    "bad mode": (["run", "scenario1", "--mode", "fast"], "--mode"),
    "negative t-final": (["run", "scenario1", "--t-final", "-1"], "--t-final"),
    "garbage t-final": (["run", "scenario1", "--t-final", "soon"], "--t-final"),
    "nan dt": (["run", "scenario1", "--mode", "dynamic", "--dt", "nan"], "--dt"),
    "dt above the output step": (["run", "scenario1", "--mode", "dynamic", "--dt", "0.1"], "dt"),
    "bad avoidance": (["run", "scenario1", "--avoidance", "thick"], "--avoidance"),
    "no such folder": (["run", "scenario1", "--json", "/no/such/dir/r.json"], "does not exist"),
    "no command": ([], "command"),
    "dt not dividing the output step": (
        ["run", "scenario1", "--mode", "dynamic", "--dt", "0.003"],
        "must divide",
    ),
    "t-final below the output step": (["run", "scenario1", "--t-final", "0.004"], "t_final"),
    "torque limit not a number": (
        ["run", "scenario2", "--mode", "dynamic", "--torque-limit", "abc"],
        "--torque-limit",
    ),
}


@pytest.mark.parametrize("case", list(BAD_ARGUMENTS), ids=list(BAD_ARGUMENTS))
def test_a_bad_argument_gets_one_line_and_exit_2(
    case: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """Flags outside what is allowed: exit code 2, one line naming the flag."""
    argv, named = BAD_ARGUMENTS[case]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: "), err
    assert named in err, err


def test_bad_input_from_a_real_process_shows_no_traceback(tmp_path: Path) -> None:
    """The installed entry point prints one line and exits 2 for an out-of-domain state."""
    path = scenario_file(tmp_path, "theta_deg = [70.0, -120.0]", "theta_deg = [70.0, 0.0]")
    done = subprocess.run(
        [sys.executable, "-m", "sim", "run", path], capture_output=True, text=True, check=False
    )
    assert done.returncode == 2
    assert "Traceback" not in done.stderr and done.stderr.count("\n") == 1
    assert done.stdout == ""


def test_run_writes_the_report_and_trajectory_the_issue_names(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--json has the required keys, --trajectory the columns, at the 0.01 output step."""
    report_path, csv_path = tmp_path / "r.json", tmp_path / "t.csv"
    argv = ["run", "scenario2", "--mode", "dynamic", "--t-final", "0.5"]
    assert main([*argv, "--json", str(report_path), "--trajectory", str(csv_path)]) == 0
    assert "contacts" in capsys.readouterr().out
    report = json.loads(report_path.read_text())
    for key in ("scenario", "mode", "t_final", "target", "final", "time_to_reach", "min_W", "V"):
        assert key in report
    assert set(report["final"]) >= {"ee", "q", "omega", "distance"}
    assert set(report["time_to_reach"]) == {"0.05", "0.01"}
    assert set(report["V"]) >= {"initial", "final", "monotone"}
    assert len(report["min_W"]) == 10
    for key in ("contact_count", "contacts", "min_clearance", "max_abs_torque"):
        assert key in report
    rows = list(csv.reader(csv_path.read_text().splitlines()))
    assert rows[0] == "t,x,y,theta1,theta2,omega1,omega2,V,tau1,tau2".split(",")
    times = [float(r[0]) for r in rows[1:]]
    assert times[:3] == pytest.approx([0.0, 0.01, 0.02]) and times[-1] == pytest.approx(0.5)
    assert report["final"]["ee"] == pytest.approx([float(rows[-1][1]), float(rows[-1][2])])


def test_figure_writes_a_png(tmp_path: Path) -> None:
    """`figure` writes a PNG image that is not empty."""
    out = tmp_path / "f.png"
    assert main(["figure", "scenario1", "--t-final", "3", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000


ARM = (MODELS_DIR / "arm.xml").read_text()
BAD_MODELS = {
    "negative mass": ('mass="1" diaginertia', 'mass="-1" diaginertia', "mass and inertia"),
    "negative link radius": ('size="0.02" contype="1"', 'size="-0.02" contype="1"', "size"),
    "not XML": ("<mujoco", "<mujoco <<", "cannot load"),
    "no end-effector site": ('site name="end_effector"', 'site name="tip"', "end_effector"),
}


@pytest.mark.parametrize("case", list(BAD_MODELS), ids=list(BAD_MODELS))
def test_a_bad_arm_model_gets_one_line_and_exit_2(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A scenario whose MJCF MuJoCo rejects, or that lacks a named element, is refused."""
    old, new, named = BAD_MODELS[case]
    assert old in ARM
    (tmp_path / "arm.xml").write_text(ARM.replace(old, new, 1))
    scenario = tmp_path / "s.toml"
    scenario.write_text((MODELS_DIR / "scenario1.toml").read_text())
    assert main(["run", str(scenario)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "arm.xml" in err and named in err, err


def test_a_start_inside_the_shoulder_housing_is_refused_for_a_dynamic_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """theta = (90, 175) deg folds link 2 into the housing: refused before any step."""
    path = tmp_path / "folded.toml"
    text = (MODELS_DIR / "scenario1.toml").read_text()
    path.write_text(text.replace("theta_deg = [90.0, 120.0]", "theta_deg = [90.0, 175.0]"))
    assert main(["run", str(path), "--mode", "dynamic", "--json", str(tmp_path / "r.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "link2" in err and "shoulder_housing" in err, err
    assert not (tmp_path / "r.json").exists()


def test_a_command_line_imports_its_own_command_alone_and_a_dynamic_run_no_integrator(
    tmp_path: Path,
) -> None:
    """`run --mode dynamic` in a fresh process: of the command modules only `sim.cli.run`
    is imported, and SciPy's integrators are not (a kinematic run imports them); the run
    does what it does through the full parser."""
    out = tmp_path / "r.json"
    probe = (
        "import sys; from sim.cli import main; "
        f"code = main(['run', 'scenario2', '--mode', 'dynamic', '--t-final', '0.05', "
        f"'--json', {str(out)!r}]); "
        "print(code, sorted(m for m in sys.modules if m.startswith('sim.cli.')), "
        "'scipy.integrate' in sys.modules)"
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    last = done.stdout.strip().splitlines()[-1]
    assert last == "0 ['sim.cli.args', 'sim.cli.run'] False", last
    assert json.loads(out.read_text())["mode"] == "dynamic"
