"""A user's law given a compiled kernel: `kernel(self)` on the class of a law file.

A law file's class may offer its law through the door every law takes into the compiled
physics loop (`controller.kernel`): a method `kernel(self)` that returns a
`controller.kernel.Kernel` of two plain functions of the file and its data. The loop then
runs it compiled, at the built-ins' speed; its Python form (`acceleration`, `barriers`)
stays what the kinematic model and a law without a kernel run.

The kernel is compiled where the project caches it, not beside the user's file: its
functions are compiled as if their source were a copy of the file's bytes at
`<cache>/laws/<build>/<sha256>.py` (`cache_root`), so numba's cache files lie beside that
copy, keyed by the file's content and by the project's controller, numba and Python.
Everything that can go wrong is one line naming the file:
a kernel() that raises or returns something else, a function of the wrong number of
arguments or that does not compile to its signature; at the initial state, run once in
Python with NumPy's bounds checks, a write outside its arrays, a non-finite value or a
status other than the two.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import inspect
import os
import re
import sys
import tempfile
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
import numpy as np

import controller
from controller.kernel import ANSWERED, HAND_BACK, Kernel
from sim.choices import Array
from sim.errors import OutsideDomain, ScenarioError
from sim.kernel_switch import kernels_in_python

# What each function of the door takes, as a message names it.
ARGUMENTS = {
    "watch": "watch(t, p, q, w, data, work, W) -> V",
    "command": "command(t, p, q, w, watched, M, b, limit, data, work, u) -> status",
}
_COUNTS = {"watch": 7, "command": 11}
_RETARGETED: dict[tuple[str, Callable[..., Any]], Callable[..., Any]] = {}


def cache_root() -> Path:
    """The project's own cache: `$LYAPUNOV_ARM_CACHE`, or `lyapunov-arm` in
    `$XDG_CACHE_HOME` (`~/.cache` without it)."""
    explicit = os.environ.get("LYAPUNOV_ARM_CACHE")
    if explicit:
        return Path(explicit)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "lyapunov-arm"


def user_kernel(law: Any, label: str, source: bytes, sha256: str, dynamics: bool) -> Kernel | None:
    """The kernel of the user's object `law`, compiled, or None if its class has none.

    Args:
        law: The user's object.
        label: `FILE.py:ClassName`, for messages.
        source: The file's bytes; sha256: their SHA-256 (where the kernel is cached).
        dynamics: Whether the class says `uses_dynamics = True` (the kernel then gets M,
            b and the limits under a torque limit).

    Raises:
        ScenarioError: kernel() raises or returns no `Kernel`; a function does not
            compile to its signature.
    """
    make = getattr(law, "kernel", None)
    if make is None:
        return None
    if not callable(make):
        raise ScenarioError(f"{label}: kernel must be a method kernel(self) returning a Kernel")
    try:
        given = make()
    except BaseException as err:  # the user's code: any failure is one line
        if isinstance(err, KeyboardInterrupt):
            raise
        raise ScenarioError(f"{label}: kernel() raised {type(err).__name__}: {err}") from None
    if not isinstance(given, Kernel):
        raise ScenarioError(
            f"{label}: kernel() returned a {type(given).__name__}; allowed: a "
            "controller.kernel.Kernel"
        )
    if given.uses_dynamics and not dynamics:
        raise ScenarioError(
            f"{label}: the kernel says uses_dynamics=True and the class does not; allowed: "
            "uses_dynamics = True on the class (its acceleration then takes the dynamics "
            "too), which the kernel follows"
        )
    copy = _source_copy(source, sha256)
    functions = {}
    for name in ARGUMENTS:
        function = getattr(given, name)
        _require_arity(function, name, label)
        functions[name] = _retargeted(function, copy)
    kernel = dataclasses.replace(
        given,
        watch=functions["watch"],
        command=functions["command"],
        label=label,
        uses_dynamics=dynamics,
        cache=copy is not None,
    )
    if kernels_in_python():  # run as Python: compiled by no one
        return kernel
    for name in ARGUMENTS:
        try:
            kernel.compiled_one(name)
        except Exception as err:  # numba's errors, of many classes
            raise ScenarioError(
                f"{label}: kernel {name} does not compile as {ARGUMENTS[name]}: {_first_line(err)}"
            ) from None
    return kernel


def check_kernel(kernel: Kernel, p: Array, q: Array, w: Array, barriers: int) -> None:
    """The kernel run once in Python at the initial state, with NumPy's bounds checks:
    one line for a write outside its arrays, a non-finite value or a status other than
    the two (`ScenarioError`), or a barrier <= 0 there (`OutsideDomain`)."""
    n, label = q.shape[0], kernel.label
    W, u, work = np.zeros(barriers), np.zeros(n), np.zeros(kernel.work)
    M, b, limit = np.zeros((n, n)), np.zeros(n), np.zeros(0)
    py = {name: kernel.python_one(name) for name in ARGUMENTS}
    try:
        V = float(py["watch"](0.0, p.copy(), q.copy(), w.copy(), kernel.data.copy(), work, W))
        status = py["command"](
            0.0, p.copy(), q.copy(), w.copy(), True, M, b, limit, kernel.data.copy(), work, u
        )
    except BaseException as err:  # the user's code: a bug is one line
        if isinstance(err, KeyboardInterrupt):
            raise
        raise ScenarioError(
            f"{label}: its kernel raised {type(err).__name__} at the initial state: {err} "
            f"(W has {barriers} entries, u {n}, work {kernel.work})"
        ) from None
    if not (np.isfinite(V) and np.all(np.isfinite(W)) and np.all(np.isfinite(u))):
        raise ScenarioError(
            f"{label}: its kernel gave V = {V}, W = {W.tolist()}, u = {u.tolist()} at the "
            "initial state; allowed: finite values"
        )
    if status not in (ANSWERED, HAND_BACK):
        raise ScenarioError(
            f"{label}: its kernel's command returned {status!r} at the initial state; "
            f"allowed: {ANSWERED} (u written) or {HAND_BACK} (Python answers the update)"
        )
    if barriers and not W.min() > 0:
        raise OutsideDomain(
            f"{label}: its kernel's barrier {int(np.argmin(W))} = {W.min():.4g} at the "
            "initial state; allowed: a start where every barrier is > 0"
        )


def _require_arity(function: Any, name: str, label: str) -> None:
    if not callable(function):
        raise ScenarioError(
            f"{label}: kernel {name} is not a function; allowed: {ARGUMENTS[name]}"
        )
    code = getattr(getattr(function, "py_func", function), "__code__", None)
    if code is None or code.co_argcount != _COUNTS[name] or inspect.isclass(function):
        got = "?" if code is None else code.co_argcount
        raise ScenarioError(
            f"{label}: kernel {name} takes {got} arguments; allowed: {ARGUMENTS[name]}"
        )


def _source_copy(source: bytes, sha256: str) -> Path | None:
    """The file's bytes at `<cache>/laws/<build>/<sha256>.py`, written once, `build` the
    digest of what the kernel is compiled with (`_build`); None where that cannot be
    written (the kernel is then compiled without a disk cache)."""
    try:
        folder = cache_root() / "laws" / _build()
        path = folder / f"{sha256}.py"
        if not path.is_file():
            folder.mkdir(parents=True, exist_ok=True)
            handle, partial = tempfile.mkstemp(dir=folder, suffix=".partial")
            with os.fdopen(handle, "wb") as out:
                out.write(source)
            os.replace(partial, path)  # whole or not at all, whoever writes it first
        return path
    except (OSError, RuntimeError):  # RuntimeError: no home folder to find
        return None


@functools.cache
def _build() -> str:
    """numba caches a kernel by its own file alone, not by the project's functions it
    calls: the cache is kept apart for each version of the controller's sources, of
    numba and of the interpreter."""
    digest = hashlib.sha256(f"{numba.__version__} {sys.version}".encode())
    for path in sorted(Path(controller.__file__).parent.rglob("*.py")):
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _retargeted(function: Callable[..., Any], copy: Path | None) -> Callable[..., Any]:
    """The user's function, its code naming the cached copy as its source (where numba
    keeps its cache); the same object for the same function and copy."""
    if copy is None:
        return function
    key = (str(copy), function)
    if key not in _RETARGETED:
        source = getattr(function, "py_func", function)
        code = source.__code__.replace(co_filename=str(copy))
        _RETARGETED[key] = types.FunctionType(
            code, source.__globals__, source.__name__, source.__defaults__, source.__closure__
        )
    return _RETARGETED[key]


def _first_line(err: Exception) -> str:
    """numba's message, its colours stripped, as one line: its first line that says
    what is wrong."""
    text = re.sub(r"\x1b\[[0-9;]*m", "", str(err))
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    useful = [line for line in lines if not line.startswith(("Failed in", "During:", "File "))]
    line = (useful or lines or [type(err).__name__])[0]
    return line if len(line) <= 300 else line[:297] + "..."
