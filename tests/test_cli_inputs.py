"""Inputs and outputs of the command line: no output replaces an input, only regular files
within the cap are read, numbers beyond a cap are refused as given, flags that would do
nothing are refused, no progress bar off a terminal, and a report covers every file its
model loads. (All or nothing: `test_cli_all_or_nothing.py`.)

Each case builds its files in a fresh folder and runs the command line in this process:
exit code 2, one line on stderr naming the problem, no traceback, and every file in the
folder (the inputs among them) byte-identical afterwards.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from helpers import RUN, Setup, assert_refused, each_case, scenario, then
from sim.cli import main
from sim.folders import MODELS_DIR
from sim.limits import MAX_INPUT_FILE

# A cube MuJoCo loads from a file: the copies of the arm name it in inc.xml.
CUBE = "".join(f"v {x} {y} {z}\n" for x in (0, 0.1) for y in (0, 0.1) for z in (0, 0.1))
CUBE += "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n"


def with_mesh(folder: Path) -> None:
    """DIR/inc.xml also names the mesh file DIR/m.obj (a cube)."""
    text = (folder / "inc.xml").read_text()
    asset = "<asset><mesh name='m' file='m.obj'/></asset>"
    (folder / "inc.xml").write_text(text.replace("<custom>", asset + "<custom>"))
    (folder / "m.obj").write_text(CUBE)


def a_report(folder: Path) -> None:
    """DIR/r.json: the report of a short kinematic run of DIR/s.toml."""
    assert (
        main(["run", str(folder / "s.toml"), "--t-final", "0.5", "--json", str(folder / "r.json")])
        == 0
    )


def link(name: str, to: str, hard: bool = False) -> Setup:
    def make(folder: Path) -> None:
        (os.link if hard else os.symlink)(folder / to, folder / name)

    return make


def fifo(name: str) -> Setup:
    return lambda folder: os.mkfifo(folder / name)


def sparse(name: str, size: int) -> Setup:
    def make(folder: Path) -> None:
        with (folder / name).open("wb") as handle:
            handle.truncate(size)

    return make


def law_file(folder: Path) -> None:
    shutil.copy(MODELS_DIR / "examples" / "joint_pd.py", folder / "law.py")


def edit(name: str, old: str, new: str) -> Setup:
    def make(folder: Path) -> None:
        path = folder / name
        text = path.read_text()
        assert old in text, old
        path.write_text(text.replace(old, new, 1))

    return make


def a_dynamic_report(folder: Path) -> None:
    """DIR/r.json: the report of a short dynamic run of DIR/s.toml under a torque limit."""
    argv = ["run", str(folder / "s.toml"), "--mode", "dynamic", "--t-final", "0.05"]
    assert main([*argv, "--torque-limit", "900", "--json", str(folder / "r.json")]) == 0


def settings(**changes: object) -> Setup:
    """DIR/r.json with `changes` made to its settings (the stress's by `stress.KEY`)."""

    def make(folder: Path) -> None:
        path = folder / "r.json"
        report = json.loads(path.read_text())
        for key, value in changes.items():
            table, _, name = key.rpartition(".")
            (report["settings"][table] if table else report["settings"])[name] = value
        path.write_text(json.dumps(report))

    return make


OBSTACLE = '[[obstacle]]\nkind = "disc"\nname = "pillar"\ncentre = [1.6, 3.0]\nradius = 0.25\n'
RENDER = ["render", "scenario2", "--out", "{dir}/v.mp4", "--compare"]
STRESS = ["stress", "scenario2", "--out", "{dir}"]
SWEEP = ["sweep", "scenario2", "--grid", "2", "--out", "{dir}"]
# class -> case -> (set-up, argv with {dir}, what the line names)
CASES: dict[str, dict[str, tuple[Setup, list[str], str]]] = {
    "1 an output never replaces an input": {
        "compare-laws onto a scenario named like its table": (
            scenario("x-paper-laws-compare.md"),
            ["compare-laws", "{dir}/x-paper-laws-compare.md", "--out", "{dir}", "--quiet"],
            "is also the scenario file",
        ),
        "a stress grid onto its scenario": (
            scenario("x-paper-lyapunov-stress-grid-noise0.1.json"),
            [
                "stress",
                "{dir}/x-paper-lyapunov-stress-grid-noise0.1.json",
                "--cross",
                "noise=0.1",
                "--out",
                "{dir}",
            ],
            "is also the scenario file",
        ),
        "a stress ladder onto its scenario": (
            scenario("x-paper-lyapunov-stress-noise.png"),
            [
                "stress",
                "{dir}/x-paper-lyapunov-stress-noise.png",
                "--axis",
                "noise",
                "--out",
                "{dir}",
            ],
            "is also the scenario file",
        ),
        "a map onto its scenario": (
            scenario("x-paper-lyapunov-roa-grid2.json"),
            [
                "sweep",
                "{dir}/x-paper-lyapunov-roa-grid2.json",
                "--only",
                "roa",
                "--grid",
                "2",
                "--out",
                "{dir}",
            ],
            "is also the scenario file",
        ),
        "a rerun's --json onto the model the report names": (
            then(scenario(), a_report),
            ["run", "--from-report", "{dir}/r.json", "--json", "{dir}/arm.xml"],
            "is also the arm model",
        ),
        "--json onto a file the model includes": (
            scenario(),
            [*RUN, "--json", "{dir}/inc.xml"],
            "the arm model includes",
        ),
        "--json through a symbolic link to the scenario": (
            then(scenario(), link("link.json", "s.toml")),
            [*RUN, "--json", "{dir}/link.json"],
            "is also the scenario file",
        ),
        "--trajectory through .. onto the model": (
            scenario(),
            [*RUN, "--trajectory", "{dir}/../{name}/arm.xml"],
            "is also the arm model",
        ),
        "--json onto a hard link of the law file": (
            then(scenario(), law_file, link("hard.json", "law.py", hard=True)),
            [
                *RUN,
                "--mode",
                "dynamic",
                "--law",
                "{dir}/law.py:JointPD",
                "--json",
                "{dir}/hard.json",
            ],
            "is also the law file",
        ),
    },
    "4 only regular files within the cap": {
        "a scenario that is a FIFO": (
            fifo("f.toml"),
            ["run", "{dir}/f.toml"],
            "not a regular file",
        ),
        "a scenario that is /dev/zero": (
            lambda _f: None,
            ["run", "/dev/zero"],
            "not a regular file",
        ),
        "a report that is a FIFO": (
            fifo("r.fifo"),  # not *.json, which the suite's strict check reads after each test
            ["run", "--from-report", "{dir}/r.fifo"],
            "not a regular file",
        ),
        "a report that is /dev/zero": (
            lambda _f: None,
            ["run", "--from-report", "/dev/zero"],
            "not a regular file",
        ),
        "a model that includes a FIFO": (
            then(scenario(), lambda f: os.unlink(f / "inc.xml"), fifo("inc.xml")),
            RUN,
            "included file 'inc.xml' is not a regular file",
        ),
        "a scenario over the cap": (
            sparse("big.toml", MAX_INPUT_FILE + 1),
            ["run", "{dir}/big.toml"],
            f"larger than {MAX_INPUT_FILE} bytes",
        ),
        "a model whose mesh file is a FIFO": (
            then(scenario(), with_mesh, lambda f: os.unlink(f / "m.obj"), fifo("m.obj")),
            RUN,
            "asset file 'm.obj' is not a regular file",
        ),
        "an include over the cap": (
            then(scenario(), sparse("inc.xml", MAX_INPUT_FILE + 1)),
            RUN,
            f"larger than {MAX_INPUT_FILE} bytes",
        ),
        "an include that is missing": (
            then(scenario(), lambda f: os.unlink(f / "inc.xml")),
            RUN,
            "included file 'inc.xml' not found",
        ),
    },
    "6 numbers": {
        "a timestep of 5e-324 on the command line": (
            lambda _f: None,
            ["run", "scenario2", "--mode", "dynamic", "--dt", "5e-324"],
            "t_final / dt: inf physics steps",
        ),
        "a viewer at 1e-9 times real time": (
            lambda _f: None,
            ["view", "scenario2", "--speed", "1e-9"],
            "t_final / speed: 4e+10 s of wall time",
        ),
        "a viewer at 1e-300 times real time": (
            lambda _f: None,
            ["view", "scenario2", "--speed", "1e-300"],
            "s of wall time",
        ),
        "a value just above its cap, shown as given": (
            lambda _f: None,
            ["sweep", "scenario2", "--grid", "1001", "--out", "{dir}"],
            "grid: 1001 cells",
        ),
        "an obstacle's beta just above its cap, shown as given": (
            then(
                scenario(), edit("s.toml", "[physics]", OBSTACLE + "beta = 1000000.1\n[physics]")
            ),
            RUN,
            "obstacle[0].beta: 1000000.1; allowed: at most 1e+06",
        ),
    },
    "7 a flag is refused where it would do nothing or not what it says": {
        "--compare ''": (lambda _f: None, [*RENDER, ""], "--compare takes two of"),
        "--compare with one variant twice": (
            lambda _f: None,
            [*RENDER, "paper,paper"],
            "the same run twice",
        ),
        "--compare with one law twice": (lambda _f: None, [*RENDER, "cbf, cbf"], "the same run"),
        "--compare with a variant and a law": (
            lambda _f: None,
            [*RENDER, "paper,cbf"],
            "give two variants (paper, clearance) or two laws",
        ),
        "--compare of variants with --avoidance": (
            lambda _f: None,
            [*RENDER, "paper,clearance", "--avoidance", "clearance"],
            "--avoidance cannot be given with it",
        ),
        "--compare of laws with --law": (
            lambda _f: None,
            [*RENDER, "lyapunov,cbf", "--law", "apf"],
            "--law cannot be given with it",
        ),
        "--starts with --axis": (
            lambda _f: None,
            [*STRESS, "--axis", "noise", "--starts", "3"],
            "--starts is for --cross only",
        ),
        "--cross with one point twice": (
            lambda _f: None,
            [*STRESS, "--cross", "noise=1e-3,0.001"],
            "--cross noise must be different values",
        ),
        "--values with one point twice": (
            lambda _f: None,
            [*STRESS, "--axis", "noise", "--values", "0,0"],
            "--values must be different values",
        ),
        "a map of another law with --param": (
            lambda _f: None,
            [*SWEEP, "--law", "cbf", "--param", "alpha1"],
            "--param: for the parameter sweeps; --law cbf maps only",
        ),
        "a map of another law with --values": (
            lambda _f: None,
            [*SWEEP, "--law", "cbf", "--values", "3"],
            "--values: for the parameter sweeps",
        ),
        "a map alone with --seed": (
            lambda _f: None,
            [*SWEEP, "--only", "roa", "--seed", "3"],
            "--seed: for the parameter sweeps, which --only roa leaves out",
        ),
        "a physics map with --samples": (
            lambda _f: None,
            [*SWEEP, "--mode", "dynamic", "--samples", "2"],
            "--mode dynamic makes the map only",
        ),
        "--only roa with --decades": (
            lambda _f: None,
            [*SWEEP, "--only", "roa", "--decades", "2"],
            "which --only roa leaves out",
        ),
        "--from-report with --avoidance": (
            then(scenario(), a_report),
            ["run", "--from-report", "{dir}/r.json", "--avoidance", "clearance"],
            "--avoidance cannot be given with it",
        ),
        "a report whose torque limit has three values": (
            then(scenario(), a_dynamic_report, settings(**{"stress.torque_limit": [1, 2, 3]})),
            ["run", "--from-report", "{dir}/r.json"],
            "report field 'settings.stress.torque_limit': got [1.0, 2.0, 3.0]",
        ),
        "a report of a dynamic run from fk_start": (
            then(scenario(), a_dynamic_report, settings(fk_start=True)),
            ["run", "--from-report", "{dir}/r.json"],
            "fk_start is for a kinematic run",
        ),
        "--workers beyond a few per core": (
            lambda _f: None,
            [*STRESS, "--cross", "noise=0.1", "--starts", "10000", "--workers", "100000"],
            f"allowed: at most {4 * (os.cpu_count() or 1)}",
        ),
        "--workers beyond the runs of a ladder": (
            lambda _f: None,
            [*STRESS, "--axis", "noise", "--values", "0.1,0.2", "--workers", "3"],
            "is more than the 2 runs of this command",
        ),
        "--workers beyond the cells of a physics map": (
            lambda _f: None,
            [*SWEEP, "--mode", "dynamic", "--workers", "5"],
            "runs of this command; allowed: at most",
        ),
        "--workers with a scheduler's address": (
            lambda _f: None,
            [*STRESS, "--axis", "noise", "--scheduler", "tcp://127.0.0.1:9", "--workers", "1"],
            "runs the work on its own workers",
        ),
    },
    "8 one line": {
        "compare-laws past the longest run, stderr no terminal": (
            lambda _f: None,
            ["compare-laws", "scenario2", "--t-final", "10001", "--out", "{dir}"],
            "t_final",
        ),
    },
    "9 a report covers every file its model loads": {
        "an include changed since the report": (
            then(scenario(), a_report, edit("inc.xml", "data='0'", "data='50'")),
            ["run", "--from-report", "{dir}/r.json"],
            "or a file it includes has changed",
        ),
        "a mesh file changed since the report": (
            then(scenario(), with_mesh, a_report, edit("m.obj", "v 0 0 0", "v 0 0 0.01")),
            ["run", "--from-report", "{dir}/r.json"],
            "or a file it includes has changed",
        ),
        "the model changed since the report": (
            then(scenario(), a_report, edit("arm.xml", "two_link_arm", "an_arm")),
            ["run", "--from-report", "{dir}/r.json"],
            "has changed since the report",
        ),
        "an include's hash removed from the report": (
            then(scenario(), a_report, edit("r.json", '"model_includes_sha256"', '"x"')),
            ["run", "--from-report", "{dir}/r.json"],
            "has changed since the report",
        ),
    },
}


@each_case(CASES)
def test_a_refused_input_or_output_is_one_line_exit_2_and_changes_no_file(
    cls: str, name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    setup, argv, named = CASES[cls][name]
    setup(tmp_path)
    args = [a.replace("{dir}", str(tmp_path)).replace("{name}", tmp_path.name) for a in argv]
    assert_refused(args, tmp_path, capsys, 2, named)


def test_a_report_names_the_hash_of_each_file_its_model_includes(tmp_path: Path) -> None:
    """The included MJCF and the mesh file it names, each by its name there."""
    then(scenario(), with_mesh)(tmp_path)
    a_report(tmp_path)
    report = json.loads((tmp_path / "r.json").read_text())
    assert list(report["model_includes_sha256"]) == ["inc.xml", "m.obj"]
    assert main(["run", "--from-report", str(tmp_path / "r.json")]) == 0
