"""Output files written atomically: JSON, text, CSV trajectories, and any file a program
writes through a path (ffmpeg).

Every output goes to a temporary file beside its target and is renamed into place, so an
interrupted write (an exception, Ctrl-C) leaves the previous file, or none, never a part;
inside `all_or_nothing`, the renames wait until every output of the block is written.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, BinaryIO

import numpy as np

from sim.errors import OutputError
from sim.json_document import SCHEMA_VERSION, JsonObject, JsonValue, json_object
from sim.trajectory import Trajectory
from sim.value_checks import require_folder

if TYPE_CHECKING:
    from _typeshed import DataclassInstance
from sim.value_checks import quote


def check_writable(path: Path) -> None:
    """Fail before a run, not after it, when `path` cannot be written.

    Checks the name's length against the file system's limit, that the folder exists and
    takes a new file (a temporary one is made and removed, as the atomic write will), and
    that an existing output is a file that can be replaced.
    """
    folder = path.parent if str(path.parent) else Path(".")
    shown = quote(str(path))
    require_folder(folder, "output folder", OutputError)
    limit = _name_max(folder)
    # The temporary file beside it (`atomic_path`) is ".NAME.XXXXXXXXSUFFIX": leave room.
    room = limit - len("..") - 8 - len(path.suffix)
    if len(path.name.encode()) > room:
        raise OutputError(
            f"output name {quote(path.name[:40] + '...')} is {len(path.name.encode())} bytes; "
            f"allowed: {room} on this file system"
        )
    if path.is_dir():
        raise OutputError(f"output {shown} is a directory; give a file path")
    if path.exists() and not path.is_file():
        raise OutputError(f"output {shown} exists and is not a regular file")
    try:
        fd, name = tempfile.mkstemp(dir=folder, prefix=".probe.")
        os.close(fd)
        os.unlink(name)
    except OSError as err:
        raise OutputError(
            f"output folder {quote(str(folder))} is not writable: {err.strerror}"
        ) from None


def check_distinct(
    outputs: list[tuple[str, Path | None]], inputs: list[tuple[str, Path | None]]
) -> None:
    """No output may be another output or an input of the same command: paths compared
    with symbolic links and `..` resolved, and an existing file by its inode (a hard link).

    Args:
        outputs: (flag or "output", path) pairs, the path None when not given.
        inputs: (what, path) pairs, the path None when there is none.

    Raises:
        OutputError: Two of them are the same file.
    """
    seen: dict[object, str] = {}
    for role, path in [*inputs, *outputs]:
        if path is None:
            continue
        try:
            status = path.stat()
            key: object = (status.st_dev, status.st_ino)
        except OSError:
            key = path.resolve()
        if key in seen:
            raise OutputError(
                f"{role} {quote(str(path))} is also the {seen[key]}; an output must be a "
                "file of its own, neither another output nor an input"
            )
        seen[key] = role


def _name_max(folder: Path) -> int:
    try:
        return int(os.pathconf(folder, "PC_NAME_MAX"))
    except (OSError, ValueError):
        return 255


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
        raise OutputError(f"output {quote(str(path))} cannot be written: {err.strerror}") from None
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        # mkstemp makes the file private (0600); outputs are for sharing: use the umask.
        umask = os.umask(0)
        os.umask(umask)
        tmp.chmod(0o666 & ~umask)
        if _PENDING:
            _PENDING[-1].append((tmp, path))
        else:
            os.replace(tmp, path)
    except OSError as err:  # a full disk, an output that cannot be replaced
        tmp.unlink(missing_ok=True)
        raise _unwritable(path, err) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _unwritable(path: Path, err: OSError) -> OutputError:
    return OutputError(f"output {quote(str(path))} cannot be written: {err.strerror or err}")


# The files of each open `all_or_nothing` block: (temporary file, its target).
_PENDING: list[list[tuple[Path, Path]]] = []


@contextlib.contextmanager
def all_or_nothing() -> Iterator[None]:
    """Every file `atomic_path` writes inside the block waits beside its target and is
    renamed into place when the block ends without an error, else removed: a command
    with several outputs writes all of them or none, also when a rename fails after
    others succeeded (those get their previous files back). Also a decorator (of a
    command's `main`)."""
    pending: list[tuple[Path, Path]] = []
    _PENDING.append(pending)
    # The outputs renamed into place so far, each with its previous file set aside (None
    # when there was none): a rename that fails puts every one of them back.
    placed: list[tuple[Path, Path | None]] = []
    try:
        yield
        for tmp, path in pending:
            try:
                previous = _set_aside(path)
                placed.append((path, previous))
                os.replace(tmp, path)
            except OSError as err:
                _put_back(placed)
                raise _unwritable(path, err) from None
    finally:
        _PENDING.remove(pending)
        for tmp, _ in pending:
            tmp.unlink(missing_ok=True)
        for _, previous in placed:
            if previous is not None:
                previous.unlink(missing_ok=True)


def _set_aside(path: Path) -> Path | None:
    """The file at `path`, if any, also under a hidden name beside it until the block's
    renames are done: a hard link, so that `path` never goes missing meanwhile, or where
    the file system has none (FAT), the file moved there."""
    if not os.path.lexists(path):
        return None
    folder = path.parent if str(path.parent) else Path(".")
    fd, name = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=".previous")
    os.close(fd)
    os.unlink(name)
    try:
        os.link(path, name, follow_symlinks=False)  # a link output stays a link
    except OSError:
        os.replace(path, name)
    return Path(name)


def _put_back(placed: list[tuple[Path, Path | None]]) -> None:
    """Each output of `placed` back to its previous file, or removed if it had none."""
    for path, previous in reversed(placed):
        with contextlib.suppress(OSError):  # the rest is put back even if one cannot be
            if previous is None:
                path.unlink(missing_ok=True)
            else:
                os.replace(previous, path)


def write_atomic(path: Path, write: Callable[[BinaryIO], object]) -> None:
    """Write a file through `atomic_path`, `write` filling the open binary handle."""
    with atomic_path(path) as tmp, tmp.open("wb") as handle:
        write(handle)


def write_text(path: Path, text: str) -> None:
    """Write a text file atomically."""
    write_atomic(path, lambda handle: handle.write(text.encode("utf-8")))


def strict_json(document: JsonValue) -> JsonValue:
    """`document` with every non-finite number as null, the reason beside it.

    Standard JSON has no NaN or Infinity (Python's `json` writes them, strict readers
    reject them): a dict entry `k: inf` becomes `k: null` and `k_non_finite: "inf"`; a
    list holding some becomes a list with nulls, and the dict that holds the list gets
    `k_non_finite: {"index": "inf", ...}`.
    """
    if isinstance(document, dict):
        out: JsonObject = {}
        for key, value in document.items():
            clean = strict_json(value)
            out[key] = clean
            reasons = _non_finite(value)
            if reasons is not None:
                out[f"{key}_non_finite"] = reasons
        return out
    if isinstance(document, list | tuple):
        return [strict_json(v) for v in document]
    if isinstance(document, float) and not math.isfinite(document):
        return None
    return document


def _non_finite(value: JsonValue) -> JsonValue:
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, list | tuple):
        found: JsonObject = {
            str(i): str(v)
            for i, v in enumerate(value)
            if isinstance(v, float) and not math.isfinite(v)
        }
        return found or None
    return None


def write_json(path: Path, report: DataclassInstance) -> None:
    """Write a report (a dataclass, `sim.json_document`) atomically as standard JSON
    (`strict_json`): its `schema_version` first, then its fields in their order."""
    document = {"schema_version": SCHEMA_VERSION, **json_object(report)}
    write_text(path, json.dumps(strict_json(document), indent=2, allow_nan=False) + "\n")


def trajectory_csv(trajectory: Trajectory) -> str:
    """The trajectory as CSV text: t,x,y,theta1..thetan,omega1..omegan,V[,tau1..taun]."""
    tr = trajectory
    joints = range(1, tr.q.shape[1] + 1)
    columns = [tr.t[:, None], tr.p, tr.q, tr.w, tr.V[:, None]]
    names = ["t", "x", "y", *(f"theta{k}" for k in joints), *(f"omega{k}" for k in joints), "V"]
    if tr.tau is not None:
        columns.append(tr.tau)
        names += [f"tau{k}" for k in joints]
    buffer = io.StringIO()
    np.savetxt(
        buffer, np.hstack(columns), delimiter=",", fmt="%.12g", header=",".join(names), comments=""
    )
    return buffer.getvalue()
