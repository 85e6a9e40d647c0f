"""SIGTERM and SIGHUP end a command as Ctrl-C does, from its first
moment, and a second signal during the clean-up neither hangs it nor cuts it short.

Each command starts in a session of its own; the signal goes to that process group, and
only that group's processes are looked at, never the test runner's own workers.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from helpers import default_signals


def _group(pgid: int) -> list[int]:
    """The live processes of process group `pgid` (zombies are dead: left out)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[2]) == pgid and fields[0] != "Z":
                found.append(int(entry.name))
    return found


RENDER = ["render", "scenario2", "--size", "64x48", "--quiet", "--out", "{dir}/video.mp4"]
MAP = ["sweep", "scenario2", "--mode", "dynamic", "--grid", "3"]
SWEEP = [*MAP, "--workers", "2"]
# case -> (argv after `python -m sim`, processes the group has when the work is under
# way, the signals sent one after the other)
CASES = {
    "Ctrl-C during a render": (RENDER, 2, (signal.SIGINT,)),  # python and ffmpeg
    "SIGTERM during a render": (RENDER, 2, (signal.SIGTERM,)),
    "SIGHUP during a physics map on two workers": (
        [*SWEEP, "--out", "{dir}"],
        3,
        (signal.SIGHUP,),
    ),
    "Ctrl-C twice during a physics map on two workers": (
        [*SWEEP, "--out", "{dir}"],
        3,
        (signal.SIGINT, signal.SIGINT),
    ),
    "SIGTERM during a physics map on a LocalCluster": (
        [*MAP, "--scheduler", "local", "--workers", "1", "--out", "{dir}"],
        3,  # python, multiprocessing's resource tracker and the Dask worker
        (signal.SIGTERM,),
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_signal_ends_the_command_with_no_file_and_no_process_left(
    case: str, tmp_path: Path
) -> None:
    argv, under_way, signals = CASES[case]
    (tmp_path / "video.mp4").write_bytes(b"the previous video")
    process = subprocess.Popen(
        [sys.executable, "-m", "sim", *(a.replace("{dir}", str(tmp_path)) for a in argv)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=default_signals,
    )
    try:
        while len(_group(process.pid)) < under_way and process.poll() is None:
            time.sleep(0.02)
        assert process.poll() is None, "the command ended before it could be signalled"
        for each in signals:
            os.killpg(process.pid, each)
            time.sleep(0.05)
        _, err = process.communicate()
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    assert process.returncode == 128 + signals[0], err
    assert err == "interrupted\n", err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["video.mp4"]
    assert (tmp_path / "video.mp4").read_bytes() == b"the previous video"
    assert _group(process.pid) == []


@pytest.mark.parametrize(
    ("signum", "to_the_group"),
    [(signal.SIGINT, True), (signal.SIGTERM, False)],
    ids=["Ctrl-C to the demo's process group", "SIGTERM to the demo alone"],
)
def test_a_signal_during_the_demo_leaves_no_part_and_no_process(
    signum: int, to_the_group: bool, tmp_path: Path
) -> None:
    """The demo's parts run in processes of their own, each writing its files and running
    ffmpeg: signalled while they work, with the group or through the parent, each
    removes its temporary files and raw frames and ends its ffmpeg."""
    from sim.studies.demo import demo_outputs

    out, scratch = tmp_path / "out", tmp_path / "tmp"
    out.mkdir()
    scratch.mkdir()
    process = subprocess.Popen(
        [sys.executable, "-m", "sim", "demo", "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=default_signals,
        env={**os.environ, "TMPDIR": str(scratch)},
    )
    try:
        # Under way: the crossing's part writing its raw frames, the other part running.
        while process.poll() is None and not (
            any(scratch.iterdir()) and len(_group(process.pid)) >= 3
        ):
            time.sleep(0.02)
        assert process.poll() is None, "the demo ended before it could be signalled"
        if to_the_group:
            os.killpg(process.pid, signum)
        else:
            process.send_signal(signum)
        _, err = process.communicate()
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    assert process.returncode == 128 + signum, err
    assert err == "interrupted\n", err
    assert {p.name for p in out.iterdir()} <= {p.name for p in demo_outputs(out)}
    assert list(scratch.iterdir()) == []
    assert _group(process.pid) == []


# The command's sitecustomize (PYTHONPATH): when `python -m sim` first looks for MODULE,
# SIGNUM arrives in code run by `exec` of a string, as a Ctrl-C does that lands in a
# dataclass's generated methods while the command line is imported.
SIGNAL_ON_IMPORT = """
import importlib.abc, signal, sys

class SignalOnImport(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name == {module!r}:
            exec("signal.raise_signal({signum})")
        return None

sys.meta_path.insert(0, SignalOnImport())
"""


@pytest.mark.parametrize(
    ("module", "signum"),
    [
        ("sim.cli", signal.SIGINT),
        # Imported by the initialisation of MuJoCo's C extension mujoco._specs, which
        # turns the signal into an ImportError ("initialization failed").
        ("mujoco._structs", signal.SIGTERM),
    ],
)
def test_a_signal_during_the_imports_ends_the_command_as_one_during_its_work(
    module: str, signum: int, tmp_path: Path
) -> None:
    (tmp_path / "sitecustomize.py").write_text(
        SIGNAL_ON_IMPORT.format(module=module, signum=int(signum))
    )
    result = subprocess.run(
        [sys.executable, "-m", "sim", "run", "scenario1", "--json", str(tmp_path / "r.json")],
        env={**os.environ, "PYTHONPATH": str(tmp_path), "PYTHONDONTWRITEBYTECODE": "1"},
        capture_output=True,
        text=True,
        preexec_fn=default_signals,
    )
    assert (result.returncode, result.stderr) == (128 + signum, "interrupted\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sitecustomize.py"]


def test_the_workers_of_a_command_killed_outright_end_with_it() -> None:
    """SIGKILL to the command alone (no clean-up runs): its pool workers, which ignore the
    signals that end a command, are ended by the kernel as their parent goes, instead of
    waiting on a queue for ever with the command's stderr open."""
    process = subprocess.Popen(
        [sys.executable, "-m", "sim", *SWEEP, "--out", tempfile.mkdtemp()],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
        preexec_fn=default_signals,
    )
    try:
        while len(_group(process.pid)) < 3 and process.poll() is None:
            time.sleep(0.02)
        assert process.poll() is None, "the command ended before it could be killed"
        os.kill(process.pid, signal.SIGKILL)
        process.wait()
        # The kernel sends the workers SIGKILL as the parent exits; they are gone once
        # scheduled. The bound only keeps a regression from hanging the suite.
        for _ in range(1500):
            if not _group(process.pid):
                break
            time.sleep(0.02)
        assert _group(process.pid) == []
    finally:
        if _group(process.pid):
            os.killpg(process.pid, signal.SIGKILL)
        assert process.stderr is not None
        process.stderr.close()
