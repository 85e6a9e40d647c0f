"""Simulation, physics validation and output for the Lyapunov-controlled arm.

Everything that touches MuJoCo, SciPy, files and the terminal lives here; the control
law itself is in `controller`. A short session:

    from sim import load_scenario, run
    scenario = load_scenario("scenario2")
    result = run(scenario, mode="dynamic")
    print(result.report["final"]["distance"], result.report["contact_count"])
"""

import os

# EGL renders headless (Mesa's software EGL where there is no GPU). It must be chosen
# before mujoco is first imported; a user's own MUJOCO_GL wins.
os.environ.setdefault("MUJOCO_GL", "egl")

from sim.errors import SimError
from sim.runner import RunResult, run
from sim.scenario import Scenario, load_scenario

__all__ = ["RunResult", "Scenario", "SimError", "load_scenario", "run"]
__version__ = "0.1.0"
