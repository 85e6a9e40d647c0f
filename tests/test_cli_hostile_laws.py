"""Hostile user laws: a law's answer on arms of more than two links, a law's own barriers
outside their domain at the start, and a law that ends the process it runs in.

Each refused case builds its law file in a fresh folder and runs the command line in this
process: the exit code (2 for bad input, 1 for a law failing at a step, 2 for a worker
that died), one line on stderr naming the problem, no traceback, and every file in the
folder unchanged. A law ending the command's own process is run in a child process: the
command ends with the law's status and says nothing, as the law page states.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from helpers import Setup, assert_refused, each_case, filled, folder_snapshot

LAWS = """
import os

class Law:
    def __init__(self, setup):
        pass
    def acceleration(self, t, q, w):
        return -w

class Two(Law):
    def acceleration(self, t, q, w):
        return [0.0, 0.0]

class TwoLater(Law):
    def acceleration(self, t, q, w):
        return [0.0, 0.0] if t > 0 else -w

class NegativeBarrier(Law):
    barrier_names = ("b",)
    def barriers(self, t, q, w):
        return [-1.0]

class ZeroBarrier(NegativeBarrier):
    def barriers(self, t, q, w):
        return [1.0, 0.0]
    barrier_names = ("a", "b")

class ExitNow(Law):
    def acceleration(self, t, q, w):
        os._exit(7)

class ExitLater(Law):
    def acceleration(self, t, q, w):
        if t > 0.3:
            os._exit(7)
        return -w
"""
TWELVE_LINKS = """
name = "twelve"
t_final = 1.0
[arm]
lengths = [1.0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
[target]
x = 2.0
y = 1.5
[initial]
theta_deg = [60.0, 10.0, 10.0, 10.0, 10.0, 10.0, -10.0, -10.0, -10.0, -10.0, -10.0, -10.0]
[gains]
alpha = [100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0]
"""


def files(d: Path) -> None:
    (d / "law.py").write_text(LAWS)
    (d / "twelve.toml").write_text(TWELVE_LINKS)


def law(command: str, where: str, name: str, *extra: str) -> list[str]:
    """`command` of `where` by law.py's class `name`, briefly."""
    return [command, where, "--t-final", "0.4", "--law", f"{{dir}}/law.py:{name}", *extra]


DYNAMIC = ("--mode", "dynamic")
OUT = ("--out", "{dir}")

# class -> case -> (argv with {dir}, exit code, what the line names)
CASES: dict[str, dict[str, tuple[list[str], int, str]]] = {
    "C a law's answer has one value per joint of the arm": {
        "2 values on 3 links on MuJoCo": (
            law("run", "scenario3", "Two", *DYNAMIC),
            2,
            "returned shape (2,) at t = 0.0000 s; allowed: (3,), one per joint",
        ),
        "2 values on 3 links, kinematic": (law("run", "scenario3", "Two"), 2, "allowed: (3,)"),
        "2 values on 12 links on MuJoCo": (
            law("run", "{dir}/twelve.toml", "Two", *DYNAMIC),
            2,
            "allowed: (12,), one per joint",
        ),
        "2 values on 3 links after the start on MuJoCo": (
            law("run", "scenario3", "TwoLater", *DYNAMIC),
            1,
            "returned shape (2,) at t = 0.00",
        ),
        "a sweep of 3 links": (law("sweep", "scenario3", "Two", "--grid", "2", *OUT), 2, "(3,)"),
        "a stress test of 3 links": (law("stress", "scenario3", "Two", *OUT), 2, "(3,)"),
        "a render of 3 links": (
            law("render", "scenario3", "Two", "--out", "{dir}/v.mp4"),
            2,
            "(3,)",
        ),
    },
    "D a law's own barrier not positive at the start is bad input": {
        "negative, kinematic": (
            law("run", "scenario1", "NegativeBarrier"),
            2,
            "barrier b = -1 at the initial state; allowed: a start where every barrier is > 0",
        ),
        "negative on MuJoCo": (
            law("run", "scenario1", "NegativeBarrier", *DYNAMIC),
            2,
            "barrier b = -1 at the initial state",
        ),
        "zero, the second of two": (law("run", "scenario1", "ZeroBarrier"), 2, "barrier b = 0"),
        "a comparison": (
            law("compare", "scenario1", "NegativeBarrier", "--t-final", "1", *OUT),
            2,
            "barrier b = -1",
        ),
        "a sweep": (
            law("sweep", "scenario1", "NegativeBarrier", "--grid", "2", *OUT),
            2,
            "barrier b = -1",
        ),
        "a stress test on 3 links": (
            law("stress", "scenario3", "NegativeBarrier", *OUT),
            2,
            "barrier b = -1",
        ),
    },
    "F a law that ends a worker process": {
        "a stress test's worker": (
            law("stress", "scenario1", "ExitLater", "--workers", "2", *OUT),
            2,
            "a worker process died after 0 of",
        ),
        "a sweep's worker": (
            law("sweep", "scenario1", "ExitLater", "--grid", "2", "--workers", "2", *OUT),
            2,
            "a worker process died after 0 of",
        ),
    },
}


@each_case(CASES)
def test_a_hostile_law_is_one_line_and_changes_no_file(
    cls: str, name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv, code, named = CASES[cls][name]
    files(tmp_path)
    assert_refused(filled(argv, tmp_path), tmp_path, capsys, code, named)


@pytest.mark.parametrize(
    "argv",
    [
        law("run", "scenario3", "Law"),
        law("run", "scenario3", "Law", *DYNAMIC),
        law("run", "{dir}/twelve.toml", "Law", *DYNAMIC),
    ],
    ids=["3 links, kinematic", "3 links on MuJoCo", "12 links on MuJoCo"],
)
def test_a_law_answering_one_value_per_joint_runs_on_a_longer_arm(
    argv: list[str], tmp_path: Path
) -> None:
    from sim.cli import main

    files(tmp_path)
    assert main(filled(argv, tmp_path)) == 0


FOLDER_LAW: dict[str, tuple[Setup, str]] = {
    "acceleration at once": (files, "ExitNow"),
    "acceleration at t > 0.3 s": (files, "ExitLater"),
    "the file as it loads": (lambda d: (d / "law.py").write_text("import os\nos._exit(7)\n"), "L"),
}


@pytest.mark.parametrize("case", FOLDER_LAW)
def test_a_law_ending_the_commands_own_process_ends_it_with_its_status_and_writes_nothing(
    case: str, tmp_path: Path
) -> None:
    setup, name = FOLDER_LAW[case]
    setup(tmp_path)
    before = folder_snapshot(tmp_path)
    argv = law("run", "scenario1", name, *DYNAMIC, "--json", "{dir}/r.json")
    done = subprocess.run(
        [sys.executable, "-m", "sim", *filled(argv, tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert (done.returncode, done.stderr) == (7, ""), done.stderr
    assert folder_snapshot(tmp_path) == before
