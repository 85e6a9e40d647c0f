"""numba's cache kept to today's sources (`sim.compile_cache`): a compiled function is
loaded with the functions it calls as they are now, not as they were when it was cached."""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import sim
from sim.compile_cache import STAMP, keep_fresh, sources_digest

SIM = Path(sim.__file__).parent

CALLEE = """
import numba

@numba.njit(cache=True)
def step(x):
    return x + {}
"""
CALLER = """
import numba
from controller.callee import step

@numba.njit(cache=True)
def twice(x):
    return 2.0 * step(x)
"""


def _project(root: Path, increment: float) -> None:
    """A project of one compiled function calling one from another file."""
    (root / "controller").mkdir(exist_ok=True)
    (root / "controller" / "__init__.py").write_text("")
    (root / "controller" / "callee.py").write_text(CALLEE.format(increment))
    (root / "controller" / "caller.py").write_text(CALLER)


def _twice_one(root: Path, fresh: bool) -> float:
    """`twice(1.0)` in a new process, after `keep_fresh(root)` when `fresh`."""
    script = textwrap.dedent(f"""
        import sys
        from pathlib import Path
        sys.path.insert(0, {str(root)!r})
        from sim.compile_cache import keep_fresh
        if {fresh}:
            keep_fresh(Path({str(root)!r}))
        from controller.caller import twice
        print(twice(1.0))
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return float(done.stdout)


def test_an_edit_of_a_called_function_in_another_file_reaches_the_cached_caller(
    tmp_path: Path,
) -> None:
    _project(tmp_path, 1.0)
    assert _twice_one(tmp_path, fresh=True) == 4.0
    _project(tmp_path, 2.0)
    assert _twice_one(tmp_path, fresh=False) == 4.0  # numba alone: the old callee
    assert _twice_one(tmp_path, fresh=True) == 6.0


def test_cache_files_stay_while_the_sources_are_the_same_and_go_when_one_changes(
    tmp_path: Path,
) -> None:
    _project(tmp_path, 1.0)
    cache = tmp_path / "controller" / "__pycache__"
    cache.mkdir()
    keep_fresh(tmp_path)
    assert (tmp_path / STAMP).read_text() == sources_digest(tmp_path)
    kept = cache / "caller.twice-5.py311.nbi"
    kept.write_bytes(b"index")
    keep_fresh(tmp_path)
    assert kept.exists()
    _project(tmp_path, 3.0)
    keep_fresh(tmp_path)
    assert not kept.exists()
    assert (tmp_path / STAMP).read_text() == sources_digest(tmp_path)


def test_importing_sim_removes_the_caches_of_sources_that_changed(tmp_path: Path) -> None:
    """`import sim` itself makes the check: a copy of the package beside a project whose
    stamp is another digest's loses that project's cache files."""
    shutil.copytree(SIM, tmp_path / "sim", ignore=shutil.ignore_patterns("__pycache__"))
    _project(tmp_path, 1.0)
    cache = tmp_path / "controller" / "__pycache__"
    cache.mkdir()
    old = cache / "caller.twice-5.py311.nbi"
    old.write_bytes(b"index")
    (tmp_path / STAMP).parent.mkdir()
    (tmp_path / STAMP).write_text("the digest of other sources")
    # -S: without site-packages, where the installed project's own sim would be found first.
    script = "import sim, sys; sys.exit(not sim.__file__.startswith(sys.argv[1]))"
    done = subprocess.run(
        [sys.executable, "-S", "-c", script, str(tmp_path)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert not old.exists()
    assert (tmp_path / STAMP).read_text() == sources_digest(tmp_path)


def test_a_tree_that_cannot_be_read_leaves_the_caches_and_the_import_alone(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """An editor's lock beside a source (a dangling link `.#callee.py`) is no source, and
    a source that cannot be read (gone while it is read) skips the check."""
    _project(tmp_path, 1.0)
    (tmp_path / "controller" / ".#callee.py").symlink_to(tmp_path / "nowhere")
    keep_fresh(tmp_path)
    assert (tmp_path / STAMP).read_text() == sources_digest(tmp_path)
    cache = tmp_path / "controller" / "__pycache__"
    cache.mkdir()
    kept = cache / "caller.twice-5.py311.nbi"
    kept.write_bytes(b"index")
    _project(tmp_path, 2.0)

    def gone(self: Path) -> bytes:
        raise FileNotFoundError(self)

    monkeypatch.setattr(Path, "read_bytes", gone)
    keep_fresh(tmp_path)
    assert kept.exists()
