"""numba's on-disk cache of the project's compiled functions, kept to today's sources.

numba compiles a cached function again when its own file changes, not when a function
it calls from another file does: after an edit of `controller/obstacles/superellipse.py`
alone, `box_value` (in `box.py`) would still be loaded with the old search inlined in
it, and every run and test would use that. So the caches of `controller`, `sim` and
`benchmarks` count as one: a digest of their sources is kept beside them, and the first
import of `sim` in a process that finds it changed removes every cache file of the
three before anything is compiled or loaded. The check is made once a process: one that
was running before an edit still compiles from the sources it imported. A tree that
cannot be read or written as this needs (an installed copy in a read-only folder, a file
gone while it is read) is left to numba alone, as is a cache that `NUMBA_CACHE_DIR` puts
elsewhere.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# The benchmarks are the checkout's (where pyproject.toml lies beside them), not packaged:
# beside an installed copy, a folder of that name is another distribution's.
FOLDERS = ("controller", "sim", "benchmarks")
STAMP = Path("sim", "__pycache__", "numba-sources.sha256")  # under the root


def sources_digest(root: Path = ROOT) -> str:
    """SHA-256 over the Python sources of `_folders(root)`, in path order (numba keeps
    its own version and the interpreter's in each cache file's name and index).

    Raises:
        OSError: A source could not be read.
    """
    digest = hashlib.sha256()
    for path in sorted(_sources(root)):
        digest.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def keep_fresh(root: Path = ROOT) -> None:
    """Remove the cache files of `_folders(root)` unless its `STAMP` holds today's
    `sources_digest`, then write it there; nothing where the tree cannot be read or
    written so."""
    stamp = root / STAMP
    try:
        digest = sources_digest(root)
        if stamp.is_file() and stamp.read_bytes() == digest.encode():
            return
        for folder in _folders(root):
            for path in folder.rglob("*.nb[ic]"):
                path.unlink(missing_ok=True)
        stamp.parent.mkdir(parents=True, exist_ok=True)
        # Written whole, then renamed: a process reading it sees the old digest or the new.
        partial = stamp.with_name(f"{stamp.name}.{os.getpid()}")
        partial.write_text(digest)
        partial.replace(stamp)
    except OSError:
        pass


def _folders(root: Path) -> list[Path]:
    """`FOLDERS` under `root`, the benchmarks in a checkout only."""
    checkout = (root / "pyproject.toml").is_file()
    return [root / name for name in FOLDERS if name != "benchmarks" or checkout]


def _sources(root: Path) -> list[Path]:
    """The Python sources of `_folders(root)`: regular files, no editor's hidden ones
    (`.#box.py`, a dangling link while a file is being edited)."""
    return [
        path
        for folder in _folders(root)
        for path in folder.rglob("*.py")
        if not path.name.startswith(".") and path.is_file()
    ]
