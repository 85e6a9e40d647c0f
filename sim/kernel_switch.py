"""The switch between the compiled physics loop and the interpreted one, for debugging a
law's kernel."""

from __future__ import annotations

import os

from sim.errors import OptionError

# The environment variable that runs the physics loop interpreted, each law's kernel as
# the Python code it is written in (NumPy checks every index; a debugger stops in it):
# how a kernel is debugged (`docs/write-your-own-law.md`).
KERNELS = "LYAPUNOV_ARM_KERNELS"


def kernels_in_python() -> bool:
    """Whether `KERNELS` says python; one line if it says neither that nor compiled."""
    value = os.environ.get(KERNELS, "compiled")
    if value not in ("compiled", "python"):
        raise OptionError(f"{KERNELS}={value!r}; allowed: compiled, python")
    return value == "python"
