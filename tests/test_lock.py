"""The environment is uv.lock's, and the comparison that says so finds a package moved."""

from __future__ import annotations

import os
import subprocess
import sys

from locked import LOCK, differences, expected, installed, uv_requirement


def test_every_installed_package_is_at_its_locked_version_and_nothing_else_is_installed():
    assert differences(expected(), installed()) == []


def test_a_package_upgraded_by_hand_is_named_with_both_versions():
    wanted = expected()
    have = {**wanted, "mypy": "0.1"}
    assert differences(wanted, have) == [f"mypy 0.1 is installed, the lock has {wanted['mypy']}"]


def test_a_package_missing_or_extra_is_named():
    wanted = expected()
    have = {k: v for k, v in wanted.items() if k != "numba"} | {"left-pad": "1.0"}
    assert differences(wanted, have) == [
        "left-pad 1.0 is installed but not in the lock",
        f"numba {wanted['numba']} is locked but not installed",
    ]


def test_the_lock_forks_by_interpreter_and_each_interpreter_gets_its_own_versions():
    # numpy and SciPy dropped Python 3.11 in later releases: the lock holds both lines.
    on_311 = expected(environment={"python_version": "3.11", "python_full_version": "3.11.7"})
    on_313 = expected(environment={"python_version": "3.13", "python_full_version": "3.13.1"})
    assert on_311["numpy"] != on_313["numpy"]
    assert {"numpy", "mujoco", "numba", "mypy", "uv", "lyapunov-arm"} <= on_311.keys()


def test_platform_markers_decide_what_is_installed():
    # IPython (which mediapy needs) wants pexpect for its terminal, except on Windows.
    windows = expected(environment={"sys_platform": "win32", "platform_system": "Windows"})
    linux = expected(environment={"sys_platform": "linux", "platform_system": "Linux"})
    assert {"pexpect", "ptyprocess"} == linux.keys() - windows.keys()


def test_uvs_pin_carries_the_locks_hashes_for_pip():
    line = uv_requirement()
    version = expected()["uv"]
    assert line.startswith(f"uv=={version} --hash=sha256:")
    assert line.count("--hash=sha256:") == LOCK.read_text().count(f"/uv-{version}")


def test_the_check_prints_one_line_and_exits_1_for_an_environment_off_the_lock(tmp_path):
    # A distribution ahead of the environment's on the path, at a version the lock lacks.
    info = tmp_path / "mypy-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: mypy\nVersion: 0.1\n")
    script = LOCK.parent / "tests" / "locked.py"
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    done = subprocess.run(
        [sys.executable, str(script), "check"], capture_output=True, text=True, env=env
    )
    assert done.returncode == 1
    assert done.stdout == ""
    (line,) = done.stderr.splitlines()
    assert "mypy 0.1 is installed, the lock has" in line
