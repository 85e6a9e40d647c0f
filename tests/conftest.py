"""Shared fixtures: scenario runs are computed once per session."""

from __future__ import annotations

import fcntl
import hashlib
import json
import multiprocessing
import os
import pickle
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

# The rendering backend that `sim` picks when it is imported first; a test module that
# imports mujoco before sim (isort puts it first) would otherwise fix MuJoCo's default
# GL for that whole worker, and every render after it fails to make an EGL context.
os.environ.setdefault("MUJOCO_GL", "egl")

if TYPE_CHECKING:  # the project is imported by the fixtures: xdist's controller runs none
    from sim import RunResult, Scenario

# Once numba's threads have run in a process, its worker pools start by forkserver
# (sim.studies.parallel), and most of the suite's pools are started after that. The
# server imports the project once, before it forks any worker, so that each pool's
# workers start in milliseconds instead of each importing it (seconds apiece). The
# workers are still fresh processes without numba's threads.
multiprocessing.set_forkserver_preload(
    ["__main__", "sim.studies.cells", "sim.studies.sweep.params", "sim.studies.sweep.roa"]
)

ROOT = Path(__file__).resolve().parent.parent
# A session's numba warm-up (tests/warm_numba.py): the file its processes hold locked
# while they run, named to xdist's workers (which inherit the environment).
WARM_UP_LOCK = "LYAPUNOV_ARM_TESTS_WARM_UP_LOCK"
# The source files of the compiled functions, and the functions' names in them.
COMPILED = {
    "controller/compiled.py": (
        "angles_one",
        "ends_one",
        "jacobian_one",
        "affine_one",
        "path_one",
        "path_rows",
        "nearest_one",
        "disc_one",
        "avoidance_one",
        "law",
        "ends_rows",
        "jacobian_rows",
        "affine_rows",
        "disc_rows",
        "law_rows",
        "law_rows_parallel",
    ),
    "controller/apf.py": ("apf_rows",),
    "controller/cbf_discs.py": ("disc_barriers_one",),
    "controller/qp.py": ("_factor", "_direction", "_slack", "_most_violated", "_start", "qp_one"),
    "controller/cbf_compiled.py": (
        "affine_barriers_one",
        "barrier_terms_one",
        "cbf_rows_one",
        "rows_from_terms_one",
        "solve_rows_one",
        "cbf_watch_one",
        "cbf_one",
    ),
    # The batch integrator's; the `inlined` ones are compiled inside their callers.
    "sim/integrate/closed_loop.py": ("scratch", "read_tape", "closed_loop"),
    "sim/integrate/linalg.py": ("pseudo_inverse_step", "norm"),
    "sim/integrate/imex.py": ("step_work",),
    "sim/integrate/judge.py": ("judge_one", "judge_rows"),
    "sim/integrate/runs.py": ("_begin", "_hold", "run"),
    "sim/physics/capi.py": ("full_inertia",),
    "sim/physics/compiled.py": ("advance", "replay"),
    "sim/physics/contacts.py": ("record_contacts",),
    "sim/bench/physics.py": ("_law_each",),
    "sim/bench/qp_solvers.py": ("cbf_each",),
}
_warm_up: list[subprocess.Popen[bytes]] = []


def _cache_is_warm() -> bool:
    """Whether numba's cache holds every compiled function, saved from today's sources
    (its index records the source's SHA-256, or in older numbas its time and size)."""
    try:
        for source, names in COMPILED.items():
            path = ROOT / source
            stat = path.stat()
            stamps = (hashlib.sha256(path.read_bytes()).digest(), (stat.st_mtime, stat.st_size))
            for name in names:
                (index,) = (path.parent / "__pycache__").glob(f"{path.stem}.{name}-*.nbi")
                with index.open("rb") as handle:
                    pickle.load(handle)  # numba's version
                    stamp, _ = pickle.loads(handle.read())
                if stamp not in stamps:
                    return False
    except (OSError, ValueError, pickle.UnpicklingError):
        return False
    return True


def pytest_configure(config: pytest.Config) -> None:
    """Where the session starts (xdist's controller, or the only process), a cold cache
    is filled by the warm-up's processes, side by side with the workers' collection."""
    if hasattr(config, "workerinput") or config.option.collectonly or _cache_is_warm():
        return
    handle, path = tempfile.mkstemp(prefix="lyapunov-arm-warm-up-")
    try:
        # The lock belongs to the open file, which the warm-up's processes share: it is
        # released when the last of them ends, however it ends.
        fcntl.flock(handle, fcntl.LOCK_EX)
        for parts in (("integrator",), ("loop", "law")):  # about as long as each other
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
