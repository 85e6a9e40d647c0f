"""Simulation, physics validation and output for the Lyapunov-controlled arm.

Everything that touches MuJoCo, SciPy, files and the terminal lives here; the control
law itself is in `controller`. A short session:

    from sim import load_scenario, run
    scenario = load_scenario("scenario2")
    result = run(scenario, mode="dynamic")
    print(result.report.summary.final.distance, result.report.summary.physics.contact_count)
"""

import importlib
import os
from typing import Any

# EGL renders headless (Mesa's software EGL where there is no GPU). It must be chosen
# before mujoco is first imported; a user's own MUJOCO_GL wins.
os.environ.setdefault("MUJOCO_GL", "egl")

from sim.compile_cache import keep_fresh
from sim.errors import RunFailed, SimError
from sim.version import VERSION

# Before anything of the project is compiled or loaded from numba's cache.
keep_fresh()

__all__ = [
    "RunFailed",
    "RunResult",
    "Scenario",
    "SimError",
    "json_object",
    "load_scenario",
    "run",
]
__version__ = VERSION

# The rest loads on first use, so that `python -m sim` can turn a MuJoCo that fails to
# import (a MUJOCO_GL backend that is not installed) into one line instead of a traceback.
_LAZY = {
    "RunResult": "sim.runner",
    "run": "sim.runner",
    "Scenario": "sim.scenario",
    "load_scenario": "sim.scenario",
    "json_object": "sim.json_document",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'sim' has no attribute {name!r}")
