"""Output files written atomically: JSON, text, CSV trajectories, and any file a program
writes through a path (ffmpeg).

Every output goes to a temporary file beside its target and is renamed into place, so an
interrupted write (an exception, Ctrl-C) leaves the previous file, or none, never a part.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from sim.errors import OutputError
from sim.trajectory import Trajectory


def check_writable(path: Path) -> None:
    """Fail before a run, not after it, when `path` cannot be written."""
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise OutputError(f"output {path} is a directory; give a file path")
    if not folder.is_dir():
        raise OutputError(f"output folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise OutputError(f"output folder {folder} is not writable")


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A temporary file beside `path`, with its suffix, renamed onto `path` at the end.

    An interrupted write (an exception, Ctrl-C) leaves the previous file, or none, at
    `path`, never a part. The writer gets a path, so a program that opens its own file
    (ffmpeg) and picks the format by the suffix can write through it too.
    """
    folder = path.parent if str(path.parent) else Path(".")
    try:
        fd, name = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=path.suffix)
    except OSError as err:
        raise OutputError(f"output {path} cannot be written: {err.strerror}") from None
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        # mkstemp makes the file private (0600); outputs are for sharing: use the umask.
        umask = os.umask(0)
        os.umask(umask)
        tmp.chmod(0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_atomic(path: Path, write: Callable[[BinaryIO], object]) -> None:
    """Write a file through `atomic_path`, `write` filling the open binary handle."""
    with atomic_path(path) as tmp, tmp.open("wb") as handle:
        write(handle)


def write_text(path: Path, text: str) -> None:
    """Write a text file atomically."""
    write_atomic(path, lambda handle: handle.write(text.encode("utf-8")))


def write_json(path: Path, report: dict[str, Any]) -> None:
    """Write a report atomically, keys in a stable order."""
    write_text(path, json.dumps(report, indent=2) + "\n")


def trajectory_csv(trajectory: Trajectory) -> str:
    """The trajectory as CSV text: t,x,y,theta1,theta2,omega1,omega2,V[,tau1,tau2]."""
    tr = trajectory
    columns = [tr.t[:, None], tr.p, tr.q, tr.w, tr.V[:, None]]
    header = "t,x,y,theta1,theta2,omega1,omega2,V"
    if tr.tau is not None:
        columns.append(tr.tau)
        header += ",tau1,tau2"
    buffer = io.StringIO()
    np.savetxt(buffer, np.hstack(columns), delimiter=",", fmt="%.12g", header=header, comments="")
    return buffer.getvalue()
