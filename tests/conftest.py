"""Shared fixtures: scenario runs are computed once per session."""

from __future__ import annotations

import fcntl
import json
import multiprocessing
import os
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import pytest
import warm_numba

# The rendering backend that `sim` picks when it is imported first; a test module that
# imports mujoco before sim (isort puts it first) would otherwise fix MuJoCo's default
# GL for that whole worker, and every render after it fails to make an EGL context.
os.environ.setdefault("MUJOCO_GL", "egl")
# The project's own cache (a user's law kernels, `sim.laws.file_kernel`): the suite's
# beside numba's, in the tree, not in the home folder of whoever runs it.
os.environ.setdefault(
    "LYAPUNOV_ARM_CACHE", str(Path(__file__).resolve().parent / "__pycache__" / "cache")
)

if TYPE_CHECKING:  # the project is imported by the fixtures: xdist's controller runs none
    from sim import RunResult, Scenario

# Once numba's threads have run in a process, its worker pools start by forkserver
# (sim.studies.parallel), and most of the suite's pools are started after that. The
# server imports the project once, before it forks any worker, so that each pool's
# workers start in milliseconds instead of each importing it (seconds apiece). The
# workers are still fresh processes without numba's threads.
multiprocessing.set_forkserver_preload(
    ["__main__", "sim.studies.judged_runs", "sim.studies.sweep.params", "sim.studies.sweep.roa"]
)

ROOT = Path(__file__).resolve().parent.parent
# A session's numba warm-up (tests/warm_numba.py): the file its processes hold locked
# while they run, named to xdist's workers (which inherit the environment).
WARM_UP_LOCK = "LYAPUNOV_ARM_TESTS_WARM_UP_LOCK"
_warm_up: list[subprocess.Popen[bytes]] = []
# The warm-up's processes, each the parts it runs (`tests/warm_numba.py`): about as
# long as each other.
WARM_UP_PARTS = (("integrator",), ("loop", "law"))


def pytest_configure(config: pytest.Config) -> None:
    """Where the session starts (xdist's controller, or the only process), a cold cache
    is filled by the warm-up's processes, side by side with the workers' collection."""
    if hasattr(config, "workerinput") or config.option.collectonly:
        return
    if all(warm_numba.is_warm(parts) for parts in WARM_UP_PARTS):
        return
    handle, path = tempfile.mkstemp(prefix="lyapunov-arm-warm-up-")
    try:
        # The lock belongs to the open file, which the warm-up's processes share: it is
        # released when the last of them ends, however it ends.
        fcntl.flock(handle, fcntl.LOCK_EX)
        for parts in WARM_UP_PARTS:
            _warm_up.append(
                subprocess.Popen(
                    [sys.executable, str(ROOT / "tests" / "warm_numba.py"), *parts],
                    cwd=ROOT,
                    pass_fds=(handle,),
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
            )
    finally:
        os.close(handle)
    os.environ[WARM_UP_LOCK] = path


def pytest_collection_finish(session: pytest.Session) -> None:
    """Before the first test (in each xdist worker): wait for the warm-up to end."""
    path = os.environ.get(WARM_UP_LOCK)
    if path is None:
        return
    try:
        handle = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        fcntl.flock(handle, fcntl.LOCK_SH)
    finally:
        os.close(handle)


def pytest_unconfigure(config: pytest.Config) -> None:
    for process in _warm_up:
        process.wait()
    path = os.environ.pop(WARM_UP_LOCK, None)
    if path is not None and not hasattr(config, "workerinput"):
        Path(path).unlink(missing_ok=True)


@pytest.fixture(scope="session")
def scenario1() -> Scenario:
    from sim import load_scenario

    return load_scenario("scenario1")


@pytest.fixture(scope="session")
def scenario2() -> Scenario:
    from sim import load_scenario

    return load_scenario("scenario2")


@pytest.fixture(scope="session")
def kinematic_runs(scenario1: Scenario, scenario2: Scenario) -> dict[str, RunResult]:
    from sim import run

    return {s.name: run(s, "kinematic") for s in (scenario1, scenario2)}


@pytest.fixture(scope="session")
def dynamic_clearance_runs(scenario1: Scenario, scenario2: Scenario) -> dict[str, RunResult]:
    from sim import run

    return {s.name: run(s.with_variant("clearance"), "dynamic") for s in (scenario1, scenario2)}


@pytest.fixture(scope="session")
def dynamic_paper_scenario2(scenario2: Scenario) -> RunResult:
    from sim import run

    return run(scenario2, "dynamic")


@pytest.fixture(autouse=True)
def every_json_written_is_standard(tmp_path: Path) -> Iterator[None]:
    """After each test, every JSON file in its folder is standard JSON (a strict parser,
    no NaN or Infinity): the folder is where the suite's commands write their reports."""
    yield
    folder = tmp_path

    def refuse(constant: str) -> None:
        raise AssertionError(f"non-standard JSON constant {constant}")

    for path in folder.rglob("*.json"):
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError):
            continue  # a test's own unreadable input
        if text.startswith("[" * 50):
            continue  # the hostile test's 100,000 nested brackets
        try:
            json.loads(text, parse_constant=refuse)
        except json.JSONDecodeError:
            continue  # a test's own malformed input, not a report the project wrote
