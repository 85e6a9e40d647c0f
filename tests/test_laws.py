"""Laws as plug-ins: the registry, and a user's law from a file through every command."""

from __future__ import annotations

import hashlib
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sim import Scenario
from sim.cli import main
from sim.errors import ScenarioError
from sim.folders import MODELS_DIR
from sim.laws import law_entry, law_names

HOLD = '''
import numpy as np

class Hold:
    """A PD that holds the start posture: u = kp (q0 - q) - kd w."""

    def __init__(self, setup):
        self.q0 = np.array(setup.theta0)
        self.kp = setup.params.get("kp", 25.0)

    def acceleration(self, t, q, w):
        return self.kp * (self.q0 - q) - 10.0 * w
'''

RETURN = "return self.kp * (self.q0 - q) - 10.0 * w"


def write_law(folder: Path, body: str = HOLD, name: str = "hold.py") -> Path:
    path = folder / name
    path.write_text(body)
    return path


@pytest.mark.parametrize("name", law_names())
def test_every_registered_law_has_a_table_a_description_and_runs_on_mujoco(
    name: str, scenario2: Scenario
) -> None:
    """Half a second of Scenario 2 (clearance margins) on MuJoCo: no stop, no contact,
    and the report names the law with the parameters of its table."""
    from sim import run

    entry = law_entry(name)
    assert entry.table and entry.description
    result = run(scenario2.with_variant("clearance").with_law(name), "dynamic", t_final=0.5)
    summary = result.report.summary
    assert summary.stop is None and summary.physics is not None
    assert summary.physics.contact_count == 0
    assert result.report.law["name"] == name
    assert set(entry.document(scenario2.params_of(name))) <= set(result.report.law)


def test_a_law_from_a_file_runs_on_mujoco_and_its_report_names_it_and_its_hash(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The PD holds Scenario 1's start posture on MuJoCo against gravity; the report
    names the file and records its SHA-256, and a rerun from it is the same run."""
    law = write_law(tmp_path)
    report = tmp_path / "run.json"
    spec = f"{law}:Hold"
    argv = ["run", "scenario1", "--mode", "dynamic", "--law", spec, "--t-final", "2"]
    assert main([*argv, "--json", str(report)]) == 0
    document = json.loads(report.read_text())
    assert document["law"]["name"] == spec
    assert document["law"]["sha256"] == hashlib.sha256(law.read_bytes()).hexdigest()
    q_end = np.array(document["final"]["q"])
    assert np.allclose(q_end, np.radians([90.0, 120.0]), atol=0.02)  # held, not fallen
    again = tmp_path / "again.json"
    assert main(["run", "--from-report", str(report), "--json", str(again)]) == 0
    assert again.read_bytes() == report.read_bytes()
    capsys.readouterr()


def test_a_rerun_refuses_a_law_file_that_changed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    law = write_law(tmp_path)
    report = tmp_path / "run.json"
    argv = ["run", "scenario1", "--law", f"{law}:Hold", "--t-final", "0.5"]
    assert main([*argv, "--json", str(report)]) == 0
    law.write_text(HOLD.replace("10.0 * w", "11.0 * w"))
    capsys.readouterr()
    assert main(["run", "--from-report", str(report), "--json", str(tmp_path / "x.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "changed since" in err
    assert not (tmp_path / "x.json").exists()


def test_a_law_from_a_file_renders_and_maps(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`render` writes its video; a 3 x 3 physics map on a worker process loads the law
    again from its path and judges every cell."""
    spec = f"{write_law(tmp_path)}:Hold"
    video = tmp_path / "hold.mp4"
    render = ["render", "scenario1", "--law", spec, "--t-final", "0.5", "--fps", "4"]
    assert main([*render, "--quiet", "--out", str(video)]) == 0
    assert video.stat().st_size > 0
    sweep = ["sweep", "scenario1", "--law", spec, "--mode", "dynamic", "--grid", "3"]
    assert main([*sweep, "--t-final", "0.3", "--workers", "1", "--out", str(tmp_path)]) == 0
    physics = json.loads((tmp_path / "scenario1-paper-Hold-physics-grid3-t0.3s.json").read_text())
    assert physics["law"]["name"] == spec and sum(physics["counts"].values()) > 0
    capsys.readouterr()


def test_the_documented_example_law_reaches_scenario_1_on_mujoco() -> None:
    """`models/examples/joint_pd.py`, the docs' worked example, by its scenario file."""
    from sim import load_scenario, run

    scenario = load_scenario(str(MODELS_DIR / "examples" / "scenario1-joint-pd.toml"))
    assert scenario.law_label == "JointPD"
    assert scenario.law_setup().params == {"kp": 4.0, "kd": 4.0}
    summary = run(scenario, "dynamic", t_final=6.0).report.summary
    assert summary.stop is None and summary.final.distance < 0.01
    assert summary.physics is not None and summary.physics.contact_count == 0


BAD_LAWS = {
    "a file that does not exist": (None, "Hold", "does not exist", 2),
    "no such class": (HOLD, "Missing", "defines no class 'Missing'", 2),
    "a class without acceleration": (
        "class Hold:\n    def __init__(self, setup): pass\n",
        "Hold",
        "has no method acceleration",
        2,
    ),
    "code that does not load": ("import nowhere_to_be_found\n", "Hold", "fails to load", 2),
    "a constructor that raises": (
        HOLD.replace("self.q0 =", "raise ValueError('no gains'); self.q0 ="),
        "Hold",
        "raised ValueError: no gains",
        2,
    ),
    "the wrong shape at the start": (
        HOLD.replace(RETURN, "return [0.0, 0.0, 0.0]"),
        "Hold",
        "returned shape (3,)",
        2,
    ),
    "a non-finite value at the start": (
        HOLD.replace(RETURN, "return np.nan * q"),
        "Hold",
        "allowed: finite values",
        2,
    ),
    "a non-finite value later in the run": (
        HOLD.replace(RETURN, "return (np.nan if t > 0.05 else 0.0) * q"),
        "Hold",
        "at t = 0.0510 s; allowed: finite values",
        1,
    ),
}


@pytest.mark.parametrize("case", BAD_LAWS)
def test_a_bad_law_file_is_one_line_naming_it_and_nothing_written(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    body, cls, named, code = BAD_LAWS[case]
    law = tmp_path / "law.py" if body is None else write_law(tmp_path, body, "law.py")
    out = tmp_path / "out"
    out.mkdir()
    argv = ["run", "scenario1", "--mode", "dynamic", "--law", f"{law}:{cls}", "--t-final", "1"]
    assert main([*argv, "--json", str(out / "r.json")]) == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "law.py" in err and named in err, err
    assert list(out.iterdir()) == []


def test_an_unknown_law_name_is_one_line_naming_the_allowed_ones(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["run", "scenario1", "--law", "pid"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and all(name in err for name in law_names())


MORE = """
import numpy as np

class Dyn:
    uses_dynamics = True

    def __init__(self, setup):
        self.q0 = np.array(setup.theta0)

    def acceleration(self, t, q, w, dynamics):
        return 25.0 * (self.q0 - q) - 10.0 * w


class Once:
    def __init__(self, setup):
        self.q0, self.last = np.array(setup.theta0), -1.0

    def acceleration(self, t, q, w):
        if not t > self.last:
            raise RuntimeError(f"called twice at t = {t}")
        self.last = t
        return 25.0 * (self.q0 - q) - 10.0 * w


class Deadline:
    barrier_names = ("before_half_a_second",)

    def __init__(self, setup):
        pass

    def acceleration(self, t, q, w):
        return np.zeros(2)

    def barriers(self, t, q, w):
        return [0.5 - t]


class BadBarrier(Deadline):
    def barriers(self, t, q, w):
        raise KeyError("wall")
"""


@pytest.mark.parametrize("mode", ["kinematic", "dynamic"])
def test_a_law_that_asks_for_the_dynamics_gets_none_without_a_limit_and_runs(
    mode: str, tmp_path: Path
) -> None:
    from sim import load_scenario, run

    scenario = load_scenario("scenario1").with_law(f"{write_law(tmp_path, MORE)}:Dyn")
    summary = run(scenario, mode, t_final=0.5).report.summary
    assert summary.stop is None and np.all(np.isfinite(summary.final.q))


def test_on_mujoco_the_law_is_asked_once_per_control_update_and_in_time(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Under noise and a held control: `Once` raises if asked twice at one time."""
    spec = f"{write_law(tmp_path, MORE)}:Once"
    argv = ["run", "scenario1", "--mode", "dynamic", "--law", spec, "--t-final", "0.3"]
    assert main([*argv, "--noise", "1e-3", "--control-every", "3"]) == 0, capsys.readouterr()


@pytest.mark.parametrize("mode", ["kinematic", "dynamic"])
def test_a_barrier_of_time_stops_the_run_where_it_reaches_zero(mode: str, tmp_path: Path) -> None:
    from sim import load_scenario, run

    scenario = load_scenario("scenario1").with_law(f"{write_law(tmp_path, MORE)}:Deadline")
    stop = run(scenario, mode, t_final=2.0).report.summary.stop
    assert stop is not None and stop.function == "before_half_a_second"
    assert stop.time == pytest.approx(0.5, abs=0.011)


def test_a_barrier_that_raises_is_one_line_naming_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = f"{write_law(tmp_path, MORE, 'law.py')}:BadBarrier"
    assert main(["run", "scenario1", "--mode", "dynamic", "--law", spec]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "law.py" in err and "barriers raised KeyError" in err


def test_a_law_is_two_methods_on_the_base_and_runs_on_mujoco(scenario1: Scenario) -> None:
    """`ControlLaw`'s abstract methods are the acceleration (`evaluate`) and the barriers
    (`avoidance_values`); a law that gives only those, a joint damper, runs on MuJoCo
    through the rest of the base (watch, command, no kernel: the loop's Python path)."""
    from dataclasses import dataclass

    from controller.laws.base import ControlLaw, ControlOutput
    from controller.params import ArmGeometry, Target
    from sim.physics.loop import DynamicOptions, simulate_dynamic

    assert ControlLaw.__abstractmethods__ == {"evaluate", "avoidance_values"}

    @dataclass(frozen=True)
    class Damper(ControlLaw):
        geometry: ArmGeometry
        target: Target

        def evaluate(
            self, p: np.ndarray, q: np.ndarray, w: np.ndarray, t: object = 0.0
        ) -> ControlOutput:
            none = np.zeros((*q.shape[:-1], 0))
            return ControlOutput(-5.0 * w, np.zeros_like(w), 0.5 * (w * w).sum(-1), none)

        def avoidance_values(self, p: np.ndarray, q: np.ndarray, t: object = 0.0) -> np.ndarray:
            return np.zeros((*q.shape[:-1], 0))

    s = replace(scenario1, omega0=(1.0, -1.0))
    law = Damper(s.geometry, s.target)
    assert law.kernel() is None and law.names == () and not law.uses_dynamics
    trajectory = simulate_dynamic(s, law, 1.0, DynamicOptions())
    assert trajectory.stop is None
    assert np.abs(trajectory.w[-1]).max() < 0.05 * np.abs(trajectory.w[0]).max()


def test_another_file_law_keeps_the_scenarios_law_params_and_a_registered_one_its_tables(
    tmp_path: Path,
) -> None:
    """`with_law` (what `--law` does): a scenario of a file law keeps its `[law.params]`
    for the file law it switches to, and a registered law takes its own table."""
    from sim import load_scenario

    s = load_scenario(str(MODELS_DIR / "examples" / "scenario1-joint-pd.toml"))
    other = s.with_law(f"{MODELS_DIR / 'examples' / 'joint_pd.py'}:CompiledJointPD")
    assert other.law_label == "CompiledJointPD"
    assert other.law_setup().params == {"kp": 4.0, "kd": 4.0}
    assert s.with_law("cbf").law_setup().params == s.params_of("cbf")


def test_a_file_law_scenario_is_its_pickled_copy(tmp_path: Path) -> None:
    """What a pool or Dask worker gets is the scenario itself (equal, the same hash)."""
    import pickle

    from sim import load_scenario

    s = load_scenario(str(MODELS_DIR / "examples" / "scenario1-joint-pd.toml"))
    again = pickle.loads(pickle.dumps(s))
    assert again == s and hash(again) == hash(s)


def test_a_scenario_replaced_with_a_registered_law_runs_that_law(scenario2: Scenario) -> None:
    """`dataclasses.replace(s, law="cbf")` gives the CBF law's entry; a file law's name
    that the scenario never read is one line naming the way that reads it."""
    s = replace(scenario2, law="cbf")
    assert s.entry is law_entry("cbf") and s.law_label == "cbf"
    with pytest.raises(ScenarioError, match="not the file law the scenario read; allowed: "):
        replace(scenario2, law="elsewhere.py:Law")
