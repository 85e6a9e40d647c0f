"""numba's on-disk cache of the project's compiled functions, kept to today's sources.

numba compiles a cached function again when its own file changes, not when a function
it calls from another file does: after an edit of `controller/obstacles/superellipse.py`
alone, `box_value` (in `box.py`) would still be loaded with the old search inlined in
it, and every run and test would use that. So the caches of `controller`, `sim` and
`benchmarks` count as one: a digest of their sources (with numba's, llvmlite's and the
interpreter's versions) is kept beside them, and the first import of `sim` that finds it
changed removes every cache file of the three before anything is compiled or loaded.
An installed copy whose folders cannot be written leaves numba's cache where numba puts
it, and this does nothing.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# The benchmarks are the checkout's (where pyproject.toml lies beside them), not packaged:
# beside an installed copy, a folder of that name is another distribution's.
FOLDERS = ("controller", "sim", "benchmarks")
STAMP = Path("sim", "__pycache__", "numba-sources.sha256")  # under the root


def sources_digest(root: Path = ROOT) -> str:
    """SHA-256 over numba's, llvmlite's and the interpreter's versions and the Python
    sources of `_folders(root)`, in path order."""
    versions = " ".join(importlib.metadata.version(name) for name in ("numba", "llvmlite"))
    digest = hashlib.sha256(f"{versions} {sys.version}".encode())
    paths = sorted(path for folder in _folders(root) for path in folder.rglob("*.py"))
    for path in paths:
        digest.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def keep_fresh(root: Path = ROOT) -> None:
    """Remove the cache files of `_folders(root)` unless its `STAMP` holds today's
    `sources_digest`, then write it there."""
    digest, stamp = sources_digest(root), root / STAMP
    try:
        if stamp.read_text() == digest:
            return
    except OSError:
        pass
    try:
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
