"""How the compiled integrator's functions are compiled: by numba, cached on disk beside
their modules, with NumPy's error model (as `controller.compiled`: 1 / 0 is inf and a
state beyond a wall gives inf or NaN for the code to test, not an error).

Three kinds: `compiled`, called from Python; `inlined` into their callers, the pieces
every step calls (a call passes each array it takes, and each array of its named tuples,
which costs more than most pieces' arithmetic: a batch takes 1.8 times as long with the
step's attempt called instead of inlined); and `internal`, called from compiled code
only, without the Python wrapper that would unbox those tuples (which would add about a
third to the compile time).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, TypeVar, cast

import numba

F = TypeVar("F", bound=Callable[..., Any])


class _Decorator(Protocol):
    def __call__(self, function: F) -> F:
        """The function, compiled when first called with each kind of arguments."""
        ...


def _jit(**options: Any) -> _Decorator:
    """numba.njit with the integrator's options (and its own), typed as what it does to
    a function for the code that calls it (numba's own types know no no_cpython_wrapper)."""
    return cast(_Decorator, cast(Any, numba.njit)(cache=True, error_model="numpy", **options))


compiled = _jit()
compiled_nogil = _jit(nogil=True)  # run side by side on Python threads
inlined = _jit(inline="always")
internal = _jit(no_cpython_wrapper=True)
