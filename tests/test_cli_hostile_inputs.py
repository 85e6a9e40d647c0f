"""Hostile input through files, user laws and reports: a folder where a file belongs,
values the decoders or a law's answer would trip on, values that would be accepted
without meaning anything, and one-line messages that would name the wrong problem.

Each case builds its files in a fresh folder and runs the command line in this process:
the exit code (2 for bad input, 1 for a user's law failing at a step), one line on
stderr naming the problem, no traceback, and every file in the folder unchanged.
"""

from __future__ import annotations

import functools
import json
import tempfile
from collections.abc import Callable
from pathlib import Path

import pytest

from helpers import RUN, Setup, assert_refused, each_case, filled, scenario, then
from sim.cli import main

# A user's law per way to answer wrongly, after t = 0 (at t = 0 a failure is bad input);
# `Boom` derives from BaseException, not Exception.
LAWS = """
class Boom(BaseException):
    pass

class Law:
    answer = [0.0, 0.0]
    def __init__(self, setup):
        pass
    def acceleration(self, t, q, w):
        return self.answer if t > 0 else [0.0, 0.0]

class Strings(Law):
    answer = ["1", "2"]

class Complex(Law):
    answer = [1 + 5j, 0j]

class Booleans(Law):
    answer = [True, False]

class Raises(Law):
    def acceleration(self, t, q, w):
        if t > 0:
            raise Boom("out of here")
        return [0.0, 0.0]

class InitRaises(Law):
    def __init__(self, setup):
        raise Boom("not today")

class StringBarriers(Law):
    barrier_names = ("b",)
    def barriers(self, t, q, w):
        return ["1"] if t > 0 else [1.0]
"""
DIGITS = "1" * 5000


def folder(name: str) -> Setup:
    return lambda d: (d / name).mkdir()


def file(name: str, text: str = "") -> Setup:
    return lambda d: (d / name).write_text(text)


def law_table(lines: str) -> Setup:
    """DIR/s.toml (scenario 1 on a copy of the arm) with `lines` for its [law] name."""

    def make(d: Path) -> None:
        scenario()(d)
        text = (d / "s.toml").read_text()
        (d / "s.toml").write_text(text.replace('name = "lyapunov"', lines, 1))

    return make


@functools.cache
def _report() -> str:
    """The report of a short kinematic run of scenario 1, made once."""
    with tempfile.TemporaryDirectory() as d:
        assert main(["run", "scenario1", "--t-final", "0.5", "--json", f"{d}/r.json"]) == 0
        return Path(d, "r.json").read_text()


def report(change: Callable[[dict, Path], object] = lambda _r, _d: None) -> Setup:
    """DIR/r.json: `_report` with `change` made to it (given the folder too)."""

    def make(d: Path) -> None:
        document = json.loads(_report())
        change(document, d)
        (d / "r.json").write_text(json.dumps(document))

    return make


def report_text(old: str, new: str, name: str) -> Setup:
    """DIR/`name`: `_report` with one edit of its text (not *.json if not JSON, which the
    suite's strict check reads after each test)."""
    return lambda d: (d / name).write_text(_report().replace(old, new, 1))


def _law_in(d: Path) -> dict[str, str]:
    return {"name": f"{d}/law.py:Law", "sha256": "0" * 64}


FROM_REPORT = ["run", "--from-report", "{dir}/r.json"]
WITH_LAWS = file("law.py", LAWS)


def run_law(name: str, *extra: str) -> list[str]:
    return ["run", "scenario1", "--t-final", "0.1", "--law", f"{{dir}}/law.py:{name}", *extra]


# class -> case -> (set-up, argv with {dir}, exit code, what the line names)
CASES: dict[str, dict[str, tuple[Setup, list[str], int, str]]] = {
    "A a folder where a file belongs": {
        "a scenario file": (folder("x.toml"), ["run", "{dir}/x.toml"], 2, "is a folder"),
        "a report": (folder("r.json"), FROM_REPORT, 2, "report"),
        "a law file on --law": (folder("law.py"), run_law("L"), 2, "law file"),
        "a scenario's [law] name": (
            then(law_table('name = "law.py:L"'), folder("law.py")),
            RUN,
            2,
            "law file 'law.py' is a folder",
        ),
        "the law path of a report": (
            then(
                report(lambda r, d: r["scenario_resolved"].update(law=_law_in(d))),
                folder("law.py"),
            ),
            FROM_REPORT,
            2,
            "is a folder",
        ),
        "a sweep's scenario file": (
            folder("x.toml"),
            ["sweep", "{dir}/x.toml", "--out", "{dir}"],
            2,
            "is a folder",
        ),
        "a figure's law file": (
            folder("law.py"),
            ["figure", "scenario1", "--law", "{dir}/law.py:L", "--out", "{dir}/f.png"],
            2,
            "is a folder",
        ),
        "a file the model includes": (
            then(scenario(), lambda d: (d / "inc.xml").unlink(), folder("inc.xml")),
            RUN,
            2,
            "included file 'inc.xml' is a folder",
        ),
    },
    "B no traceback from the decoders or the user's code": {
        "[law] sha256 = 5": (
            then(law_table('name = "law.py:Law"\nsha256 = 5'), WITH_LAWS),
            RUN,
            2,
            "law.sha256: got 5; allowed",
        ),
        "a report holding a 5000-digit integer": (
            report_text('"t_final": 0.5', f'"t_final": {DIGITS}', "r.report"),
            ["run", "--from-report", "{dir}/r.report"],
            2,
            "an integer of more than 4300 digits",
        ),
        "acceleration raising a BaseException": (
            WITH_LAWS,
            run_law("Raises"),
            1,
            "acceleration raised Boom: out of here",
        ),
        "a scenario file holding a 5000-digit integer": (
            then(scenario(), lambda d: (d / "s.toml").write_text(f"t_final = {DIGITS}\n")),
            RUN,
            2,
            "an integer of more than 4300 digits",
        ),
        "acceleration raising a BaseException on MuJoCo": (
            WITH_LAWS,
            run_law("Raises", "--mode", "dynamic"),
            1,
            "acceleration raised Boom",
        ),
        "__init__ raising a BaseException": (
            WITH_LAWS,
            run_law("InitRaises"),
            2,
            "InitRaises(setup) raised Boom: not today",
        ),
        "a law file raising a BaseException as it loads": (
            file("law.py", "class Boom(BaseException):\n    pass\nraise Boom('at import')\n"),
            run_law("Law"),
            2,
            "fails to load: Boom: at import",
        ),
    },
    "E a value that would mean nothing": {
        "acceleration returning strings": (WITH_LAWS, run_law("Strings"), 1, "['1', '2']"),
        "acceleration returning complex numbers": (WITH_LAWS, run_law("Complex"), 1, "(1+5j)"),
        "[law] name lyapunov with a sha256": (
            law_table(f'name = "lyapunov"\nsha256 = "{"0" * 64}"'),
            RUN,
            2,
            "law.sha256 is for a law from a file",
        ),
        "an unknown key in a report's settings": (
            report(lambda r, _d: r["settings"].update(extra=1)),
            FROM_REPORT,
            2,
            "unknown key 'settings.extra'",
        ),
        "acceleration returning booleans": (WITH_LAWS, run_law("Booleans"), 1, "real numbers"),
        "barriers returning strings": (
            WITH_LAWS,
            run_law("StringBarriers", "--mode", "dynamic"),
            1,
            "barriers returned ['1']",
        ),
        "an unknown key in a report's stress settings": (
            report(
                lambda r, _d: r["settings"].update(
                    stress={"mass_scale": 1, "noise": [0, 0], "seed": 0, "extra": 1}
                )
            ),
            FROM_REPORT,
            2,
            "unknown key 'settings.stress.extra'",
        ),
        "a figure of [law] name cbf with a sha256": (
            law_table(f'name = "cbf"\nsha256 = "{"0" * 64}"'),
            ["figure", "{dir}/s.toml", "--out", "{dir}/f.png"],
            2,
            "law.sha256 is for a law from a file",
        ),
    },
    "I a message names the field or flag, what it got and what is allowed": {
        "--out naming an existing file": (
            file("plain"),
            ["stress", "scenario2", "--axis", "noise", "--out", "{dir}/plain"],
            2,
            "argument --out: output folder '{dir}/plain' is not a folder; allowed: an existing",
        ),
        "a report whose source is a number": (
            report(lambda r, _d: r.update(source=5)),
            FROM_REPORT,
            2,
            "report field 'source': got 5; allowed: the scenario file's path",
        ),
        "a report whose scenario_resolved is a number": (
            report(lambda r, _d: r.update(scenario_resolved=5)),
            FROM_REPORT,
            2,
            "report field 'scenario_resolved': got 5; allowed: the resolved scenario",
        ),
        "a sweep's --out naming an existing file": (
            file("plain"),
            ["sweep", "scenario2", "--grid", "2", "--out", "{dir}/plain"],
            2,
            "output folder '{dir}/plain' is not a folder",
        ),
        "--json in a folder that is a file": (
            file("plain"),
            ["run", "scenario1", "--json", "{dir}/plain/r.json"],
            2,
            "is not a folder",
        ),
        "a report whose settings are a number": (
            report(lambda r, _d: r.update(settings=5)),
            FROM_REPORT,
            2,
            "report field 'settings': got 5",
        ),
    },
}


@each_case(CASES)
def test_a_hostile_file_law_or_report_is_one_line_and_changes_no_file(
    cls: str, name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    setup, argv, code, named = CASES[cls][name]
    setup(tmp_path)
    fill = str(tmp_path)
    assert_refused(
        filled(argv, tmp_path),
        tmp_path,
        capsys,
        code,
        named.replace("{dir}", fill),
    )
