"""Hostile input, class by class: every case one line, exit 2, nothing written.

Each case builds its files in a fresh folder, runs the command line in this process and
checks: exit code 2, exactly one line on stderr starting "error: ", the line names what
is wrong, and no file in the folder was created or changed.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest

from helpers import folder_snapshot
from sim.cli import main
from sim.folders import MODELS_DIR

SCENARIO2 = (MODELS_DIR / "scenario2.toml").read_text()
ARM = (MODELS_DIR / "arm.xml").read_text()
LONG = "a" * 300

Setup = Callable[[Path], list[str]]


def edited(old: str, new: str, name: str = "edited.toml", base: str = SCENARIO2) -> Setup:
    """A scenario 2 with one edit; the argv gets its path where it says {scenario}."""

    def make(folder: Path) -> list[str]:
        assert old in base, old
        path = folder / name
        path.write_text(base.replace(old, new, 1))
        return [str(path)]

    return make


def with_model(old: str, new: str) -> Setup:
    """Scenario 2 on a copy of arm.xml with one edit."""

    def make(folder: Path) -> list[str]:
        assert old in ARM, old
        (folder / "arm-edited.xml").write_text(ARM.replace(old, new, 1))
        path = folder / "edited.toml"
        path.write_text(SCENARIO2.replace('model = "arm.xml"', 'model = "arm-edited.xml"'))
        return [str(path)]

    return make


PILLAR = 'kind = "disc"\nname = "pillar"\ncentre = [1.6, 3.0]\nradius = 0.25\n'


def with_obstacles(*tables: str) -> Setup:
    """Scenario 2 with these `[[obstacle]]` tables (TOML lines each)."""
    text = "".join(f"[[obstacle]]\n{table}\n" for table in tables)
    return edited("[physics]", text + "[physics]")


def nothing(_folder: Path) -> list[str]:
    return []


def a_report(change: Callable[[dict[str, object]], object]) -> Setup:
    """A real run report of a short kinematic run of scenario 1, then `change` to it."""

    def make(folder: Path) -> list[str]:
        path = folder / "report.json"
        assert main(["run", "scenario1", "--t-final", "1", "--json", str(path)]) == 0
        report = json.loads(path.read_text())
        change(report)
        path.write_text(json.dumps(report))
        return [str(path)]

    return make


def a_directory(name: str) -> Setup:
    def make(folder: Path) -> list[str]:
        (folder / name).mkdir()
        return []

    return make


def a_file(name: str) -> Setup:
    def make(folder: Path) -> list[str]:
        (folder / name).write_text("not a folder")
        return []

    return make


def _set(path: tuple[str, ...], value: object) -> Callable[[dict[str, object]], None]:
    def change(report: dict[str, object]) -> None:
        parent: dict[str, object] = report
        for key in path[:-1]:
            parent = parent[key]  # type: ignore[assignment]
        parent[path[-1]] = value

    return change


def _dynamic_with_dt(dt: float) -> Callable[[dict[str, object]], None]:
    def change(report: dict[str, object]) -> None:
        settings = report["settings"]
        assert isinstance(settings, dict)
        settings.update(mode="dynamic", dt=dt)

    return change


# Each case: (setup, argv with {0} for the setup's first path and {dir} for the folder,
# a part of the message).
CASES: dict[str, dict[str, tuple[Setup, list[str], str]]] = {
    "1 file system": {
        "--json name too long": (
            nothing,
            ["run", "scenario1", "--json", f"{{dir}}/{LONG}.json"],
            "bytes",
        ),
        "--trajectory name too long": (
            nothing,
            ["run", "scenario1", "--trajectory", f"{{dir}}/{LONG}.csv"],
            "bytes",
        ),
        "figure --out name too long": (
            nothing,
            ["figure", "scenario1", "--out", f"{{dir}}/{LONG}.png"],
            "bytes",
        ),
        "render --out name too long": (
            nothing,
            ["render", "scenario2", "--out", f"{{dir}}/{LONG}.mp4"],
            "bytes",
        ),
        "--json is a directory": (
            a_directory("r.json"),
            ["run", "scenario1", "--json", "{dir}/r.json"],
            "directory",
        ),
        "--json inside a file": (
            a_file("plain"),
            ["run", "scenario1", "--json", "{dir}/plain/r.json"],
            "folder",
        ),
        "stress output is a directory, found before the sweep": (
            a_directory("scenario2-paper-lyapunov-stress-mass_scale.json"),
            ["stress", "scenario2", "--axis", "mass_scale", "--out", "{dir}", "--quiet"],
            "directory",
        ),
        "a name just over the room the temporary file needs": (
            nothing,
            ["run", "scenario1", "--json", f"{{dir}}/{'a' * 237}.json"],
            "bytes",
        ),
        "demo output is a directory, found before the first run": (
            a_directory("scenario1-paper-lyapunov-figure.png"),
            ["demo", "--out", "{dir}"],
            "directory",
        ),
        "compare output is a directory, found before the runs": (
            a_directory("scenario1-paper-lyapunov-compare-noladder.md"),
            ["compare", "scenario1", "--out", "{dir}", "--no-convergence"],
            "directory",
        ),
    },
    "2 models": {
        "a third hinge": (
            with_model(
                '<site name="end_effector"',
                '<body name="wrist" pos="3 0 0"><joint name="wrist" type="hinge" axis="0 0 1"/>'
                '<inertial pos="0 0 0" mass="0.1" diaginertia="1e-3 1e-3 1e-3"/></body>'
                '<site name="end_effector"',
            ),
            ["run", "{0}", "--mode", "dynamic", "--t-final", "0.1"],
            "has 3 joints",
        ),
        "a motor with gear 0": (
            with_model(
                '<motor name="elbow" class="arm" joint="elbow"/>',
                '<motor name="elbow" class="arm" joint="elbow" gear="0"/>',
            ),
            ["run", "{0}", "--mode", "dynamic", "--t-final", "0.1"],
            "gear",
        ),
        "the elbow off link 1's axis": (
            with_model('<body name="forearm" pos="3 0 0">', '<body name="forearm" pos="3 0.2 0">'),
            ["run", "{0}"],
            "x axis",
        ),
        "an elbow about x": (
            with_model('<joint name="elbow"/>', '<joint name="elbow" axis="1 0 0"/>'),
            ["run", "{0}"],
            "+z",
        ),
        "no motor on the elbow": (
            with_model('<motor name="elbow" class="arm" joint="elbow"/>', ""),
            ["run", "{0}"],
            "elbow",
        ),
        "a sensor of its own": (
            with_model("</worldbody>", "</worldbody><sensor><jointpos joint='elbow'/></sensor>"),
            ["run", "{0}"],
            "no sensors",
        ),
        "the shoulder off the origin": (
            with_model('<body name="base" pos="0 0 0">', '<body name="base" pos="0.1 0.1 0">'),
            ["run", "{0}"],
            "origin",
        ),
        "an arena too small for the compiled loop": (
            with_model("<visual>", '<size memory="18K"/><visual>'),
            ["run", "{0}"],
            "arena",
        ),
        "the elbow's motor on the shoulder": (
            with_model(
                '<motor name="elbow" class="arm" joint="elbow"/>',
                '<motor name="elbow" class="arm" joint="shoulder"/>',
            ),
            ["run", "{0}"],
            "must drive joint 'elbow'",
        ),
    },
    "3 numbers": {
        "a 401-digit beta": (
            edited("ee_roof = 1.0", "ee_roof = " + "9" * 401),
            ["run", "{0}"],
            "beta.ee_roof",
        ),
        "stress values nan": (
            nothing,
            [
                "stress",
                "scenario2",
                "--axis",
                "control_every",
                "--values",
                "nan",
                "--out",
                "{dir}",
            ],
            "finite",
        ),
        "stress values inf": (
            nothing,
            ["stress", "scenario2", "--axis", "mass_scale", "--values", "1,inf", "--out", "{dir}"],
            "finite",
        ),
        "sweep t-final 1e300": (
            nothing,
            ["sweep", "scenario2", "--t-final", "1e300", "--out", "{dir}"],
            "t_final",
        ),
        "scenario t_final 1e308": (
            edited("t_final = 40.0", "t_final = 1e308"),
            ["sweep", "{0}", "--out", "{dir}"],
            "t_final",
        ),
        "report output step 1e-300": (
            a_report(_set(("settings", "output_step"), 1e-300)),
            ["run", "--from-report", "{0}"],
            "samples",
        ),
        "report nested 100,000 deep": (
            lambda folder: [_deep(folder)],
            ["run", "--from-report", "{0}"],
            "nested",
        ),
        "control every 1e20 steps": (
            nothing,
            ["run", "scenario2", "--mode", "dynamic", "--control-every", "1" + "0" * 20],
            "control_every",
        ),
        "an obstacle of radius 1e400": (
            with_obstacles(PILLAR.replace("0.25", "1e400")),
            ["run", "{0}"],
            "obstacle[0].radius must be finite, got inf",
        ),
        "a name of 250 characters": (
            edited('name = "scenario2"', f'name = "{"n" * 250}"'),
            ["run", "{0}"],
            "characters",
        ),
    },
    "4 work without end": {
        "alpha 1e308": (
            edited("alpha = [100.0, 100.0]", "alpha = [1e308, 1e308]"),
            ["run", "{0}"],
            "gains.alpha",
        ),
        "a beta of 1e308": (edited("ee_floor = 10.0", "ee_floor = 1e308"), ["run", "{0}"], "beta"),
        "an orbit of a microsecond, sampled a mm apart": (
            with_obstacles(PILLAR + "orbit = {centre = [1.6, 2.5], radius = 0.5, period = 1e-6}"),
            ["run", "{0}"],
            "obstacle pillar travels up to 1.26e+08 m in t_final = 40 s; allowed: at most 1000 m",
        ),
        "101 obstacles": (with_obstacles(*[PILLAR] * 101), ["run", "{0}"], "101 obstacles"),
        "rates of 1e308 deg/s": (
            edited("omega_deg = [2.0, 2.0]", "omega_deg = [1e308, 1e308]"),
            ["run", "{0}"],
            "omega_deg",
        ),
        "--dt 1e-300": (
            nothing,
            ["run", "scenario2", "--mode", "dynamic", "--dt", "1e-300"],
            "physics steps",
        ),
        "dt 1e-300 in the scenario": (
            edited("dt = 0.001", "dt = 1e-300"),
            ["run", "{0}"],
            "physics steps",
        ),
        "dt 1e-300 in a report": (
            a_report(_dynamic_with_dt(1e-300)),
            ["run", "--from-report", "{0}"],
            "physics steps",
        ),
        "compare t-final 100000": (
            nothing,
            ["compare", "scenario1", "--t-final", "100000", "--out", "{dir}"],
            "t_final",
        ),
        "render t-final 1e9": (
            nothing,
            ["render", "scenario2", "--t-final", "1e9", "--out", "{dir}/v.mp4"],
            "t_final",
        ),
        "render a billion frames": (
            nothing,
            ["render", "scenario2", "--speed", "1e-6", "--out", "{dir}/v.mp4"],
            "frames",
        ),
        "sweep rtol 1e-300": (
            nothing,
            ["sweep", "scenario2", "--rtol", "1e-300", "--out", "{dir}"],
            "rtol",
        ),
        "a billion values a parameter": (
            nothing,
            ["sweep", "scenario2", "--only", "params", "--values", "1000000000", "--out", "{dir}"],
            "runs",
        ),
        "a frame every 1e300 s": (
            nothing,
            ["render", "scenario2", "--fps", "1e-300", "--out", "{dir}/v.mp4"],
            "fps",
        ),
        "sweep grid 100000": (
            nothing,
            ["sweep", "scenario2", "--grid", "100000", "--out", "{dir}"],
            "grid",
        ),
    },
    "5 conflicts": {
        "--from-report with flags": (
            a_report(lambda r: None),
            ["run", "--from-report", "{0}", "--mode", "dynamic", "--torque-limit", "5"],
            "cannot be given",
        ),
        "--from-report with --t-final": (
            a_report(lambda r: None),
            ["run", "--from-report", "{0}", "--t-final", "3"],
            "--t-final",
        ),
        "kinematic with --dt": (nothing, ["run", "scenario1", "--dt", "0.002"], "--dt"),
        "an obstacle with a velocity and an orbit": (
            with_obstacles(
                PILLAR
                + "velocity = [0.1, 0.0]\norbit = {centre = [1.6, 2.5], radius = 0.5, period = 9}"
            ),
            ["run", "{0}"],
            "obstacle[0] gives velocity and orbit; allowed: at most one of velocity, orbit",
        ),
        "two obstacles of one name": (
            with_obstacles(PILLAR, PILLAR.replace("1.6", "0.5")),
            ["run", "{0}", "--mode", "dynamic"],
            "two obstacles are named pillar",
        ),
        "kinematic with rk4": (
            nothing,
            ["run", "scenario1", "--integrator", "rk4"],
            "--integrator",
        ),
        "dynamic with --fk-start": (
            nothing,
            ["run", "scenario1", "--mode", "dynamic", "--fk-start"],
            "--fk-start",
        ),
        "--json and --trajectory the same file": (
            nothing,
            ["run", "scenario1", "--json", "{dir}/x", "--trajectory", "{dir}/x"],
            "also the --json",
        ),
        "--json onto the scenario file": (
            edited("t_final = 40.0", "t_final = 1.0"),
            ["run", "{0}", "--json", "{0}"],
            "scenario file",
        ),
        "--trajectory onto the arm model": (
            with_model("<visual>", "<visual>"),
            ["run", "{0}", "--trajectory", "{dir}/arm-edited.xml"],
            "arm model",
        ),
        "figure --out onto its scenario": (
            edited("t_final = 40.0", "t_final = 1.0"),
            ["figure", "{0}", "--out", "{0}"],
            "scenario file",
        ),
        "figure of a dynamic run with --fk-start": (
            nothing,
            ["figure", "scenario1", "--mode", "dynamic", "--fk-start"],
            "--fk-start",
        ),
        "a report's fk_start 'no'": (
            a_report(_set(("settings", "fk_start"), "no")),
            ["run", "--from-report", "{0}"],
            "fk_start",
        ),
        "a report's t_final true": (
            a_report(_set(("settings", "t_final"), True)),
            ["run", "--from-report", "{0}"],
            "t_final",
        ),
    },
    "6 one line": {
        "a key with a newline": (
            edited("ee_roof = 1.0", '"ee\\nroof" = 1.0'),
            ["run", "{0}"],
            "'beta.ee\\nroof'",
        ),
        "a table key with a tab": (
            edited("[physics]", '["phys\\tics"]'),
            ["run", "{0}"],
            "'phys\\tics'",
        ),
        "a scenario path with a newline": (nothing, ["run", "{dir}/no\nsuch.toml"], "not found"),
        "an obstacle name with a newline": (
            with_obstacles(PILLAR.replace('"pillar"', '"pil\\nlar"')),
            ["run", "{0}"],
            "obstacle name 'pil\\nlar' must be a letter",
        ),
        "[[obstacles]] for [[obstacle]]": (
            edited("[physics]", "[[obstacles]]\n" + PILLAR + "\n[physics]"),
            ["run", "{0}"],
            "unknown key 'obstacles'; did you mean 'obstacle'?",
        ),
        "a model name with a newline": (
            edited('model = "arm.xml"', 'model = "arm\\n.xml"'),
            ["run", "{0}"],
            "not found",
        ),
    },
}


def _deep(folder: Path) -> str:
    path = folder / "deep.json"
    path.write_text("[" * 100_000 + "]" * 100_000)
    return str(path)


FLAT = [(cls, name) for cls, cases in CASES.items() for name in cases]


@pytest.mark.parametrize(("cls", "name"), FLAT, ids=[f"{c}: {n}" for c, n in FLAT])
def test_a_hostile_input_is_one_line_exit_2_and_writes_nothing(
    cls: str, name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Exit code 2, one line on stderr naming the problem, no file created or changed."""
    setup, argv, named = CASES[cls][name]
    paths = setup(tmp_path)
    capsys.readouterr()
    before = folder_snapshot(tmp_path)
    args = [
        a.replace("{dir}", str(tmp_path)).replace("{0}", paths[0] if paths else "") for a in argv
    ]
    code = main(args)
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("error: "), err
    assert named in err, err
    assert folder_snapshot(tmp_path) == before


def test_every_class_has_at_least_three_cases() -> None:
    """Three cases a class at least: one case could pass by accident of its kind."""
    assert len(CASES) == 6 and all(len(cases) >= 3 for cases in CASES.values())
