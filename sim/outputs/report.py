"""Run reports (JSON) and trajectories (CSV), written atomically."""

from __future__ import annotations

import contextlib
import io
import json
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, BinaryIO

import mujoco
import numpy as np
import scipy

from sim.common import MODELS_DIR
from sim.errors import SimError
from sim.trajectory import REACH_TOLERANCES, Trajectory, largest_increase, time_to_reach

# V may rise by this much (relative to V at t = 0) between samples and still count as
# monotone: the solver's and the physics step's rounding, far below any real rise.
V_RISE_TOLERANCE = 1e-9
DISTANCE_TIMES = (10.0, 15.0)


def versions() -> dict[str, str]:
    """Versions that decide the numbers of a run."""
    from sim import __version__

    return {
        "project": __version__,
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
    }


def project_path(path: Path) -> str:
    """A path inside the project relative to its root, so reports read the same anywhere."""
    try:
        return str(path.resolve().relative_to(MODELS_DIR.parent))
    except ValueError:
        return str(path)


def _t(value: float) -> float:
    """Times as sums of steps carry rounding noise; nine decimals keep them readable."""
    return round(float(value), 9)


def trajectory_summary(trajectory: Trajectory, target: tuple[float, float]) -> dict[str, Any]:
    """The measures every run report has, from the sampled trajectory."""
    tr = trajectory
    distance = tr.distance(target)
    rise = largest_increase(tr.V)
    summary: dict[str, Any] = {
        "t_end": _t(tr.t[-1]),
        "final": {
            "ee": tr.p[-1].tolist(),
            "q": tr.q[-1].tolist(),
            "omega": tr.w[-1].tolist(),
            "distance": float(distance[-1]),
        },
        "distance_at": {
            f"{t:g}": float(np.interp(t, tr.t, distance)) for t in DISTANCE_TIMES if t <= tr.t[-1]
        },
        "time_to_reach": {},
        "min_W": dict(tr.min_W),
        "V": {
            "initial": float(tr.V[0]),
            "final": float(tr.V[-1]),
            "largest_increase": rise,
            "monotone": rise <= V_RISE_TOLERANCE * max(1.0, float(tr.V[0])),
        },
        "stop": None if tr.stop is None else str(tr.stop),
    }
    for tol in REACH_TOLERANCES:
        reached = time_to_reach(tr.t, distance, tol) if tr.stop is None else None
        summary["time_to_reach"][f"{tol:g}"] = None if reached is None else _t(reached)
    if tr.tau is not None:
        summary["contact_count"] = len(tr.contacts)
        summary["contacts"] = [
            {"t": _t(c.t), "geom1": c.geom1, "geom2": c.geom2, "depth": c.depth}
            for c in tr.contacts
        ]
        summary["min_clearance"] = dict(tr.min_clearance)
        summary["saturated_steps"] = tr.saturated_steps
        finite = tr.tau[np.all(np.isfinite(tr.tau), axis=1)]
        # A run stopped at its first step applied no torque at all.
        summary["max_abs_torque"] = (
            np.max(np.abs(finite), axis=0).tolist() if len(finite) else None
        )
    return summary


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


def check_writable(path: Path) -> None:
    """Fail before a run, not after it, when `path` cannot be written."""
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise SimError(f"output {path} is a directory; give a file path")
    if not folder.is_dir():
        raise SimError(f"output folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise SimError(f"output folder {folder} is not writable")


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
        raise SimError(f"output {path} cannot be written: {err.strerror}") from None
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
