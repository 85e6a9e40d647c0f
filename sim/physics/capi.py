"""MuJoCo's C functions as compiled code calls them: mj_step1, mj_step2, mj_step,
mj_inverse and mj_fullM, by their symbol names (numba `ExternalFunction`s over the
library the bindings ship, loaded with llvmlite), models and data passed as addresses
(`MjModel._address`). Declared by symbol name, so that numba can cache its callers on
disk; declared only for the MuJoCo versions whose signatures were checked.
"""

from __future__ import annotations

import glob
import os
from typing import Any

import llvmlite.binding as llvm
import mujoco
import numba
from numba import types

from sim.choices import Array

# MuJoCo versions whose mj_step1, mj_step2, mj_step and mj_inverse were checked to be
# void f(const mjModel*, mjData*), and mj_fullM void f(const mjModel*, const mjData*,
# mjtNum*), as the declarations below say.
SUPPORTED_MUJOCO = ("4.0.1",)


def _load_library() -> bool:
    """Make MuJoCo's C functions known to compiled code, on a supported version only."""
    if mujoco.__version__ not in SUPPORTED_MUJOCO:
        return False
    found = glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*"))
    if not found:
        return False
    llvm.load_library_permanently(found[0])
    return True


_LOADED = _load_library()
# void f(const mjModel*, mjData*), pointers passed as addresses (MjModel._address).
# Declared by symbol name, so that numba can cache the compiled loop on disk.
_SIGNATURE = types.void(types.uintp, types.uintp)
step1 = types.ExternalFunction("mj_step1", _SIGNATURE)
step2 = types.ExternalFunction("mj_step2", _SIGNATURE)
step = types.ExternalFunction("mj_step", _SIGNATURE)
inverse = types.ExternalFunction("mj_inverse", _SIGNATURE)
# void mj_fullM(const mjModel*, const mjData*, mjtNum* dst): dst's address as an integer.
# Typed Any: numba's stubs cannot call an ExternalFunction as compiled code does.
_fullM: Any = types.ExternalFunction("mj_fullM", types.void(types.uintp, types.uintp, types.uintp))


@numba.njit(cache=True)
def full_inertia(m: int, d: int, full: Array) -> None:
    """mj_fullM: data d's joint-space inertia, dense, into full (nv, nv)."""
    _fullM(m, d, full.ctypes.data)


def available() -> bool:
    """True when the compiled loop may run with the installed MuJoCo."""
    return _LOADED
