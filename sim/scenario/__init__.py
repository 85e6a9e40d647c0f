"""Scenarios: geometry, target, initial state, beta per avoidance function, alpha.

A scenario is a TOML file (the built-in ones are `models/scenario1.toml` and
`models/scenario2.toml`; copy one to make your own). It names the arm MJCF it runs on;
the MuJoCo scene (`sim.physics.scene`) is built from the two, so both modes read one source.
Angles in the file are in degrees, which writes the paper's values exactly.

The package: `spec` (what a file says, its fields checked: `ScenarioSpec`); what is built
from it, `arm_files` (the arm model), `avoidance` (the avoidance functions, their margins
and betas, the Lyapunov controller) and `law_setup` (the law); `checks` (the scene and
the start against D(V); `obstacle_checks`, the obstacles'); `model` (the `Scenario`: the spec
with what is built from it, which validates itself however it is made); and `file` (the
TOML format: `load_scenario`, `parse_scenario`, with `arm_table` for `[arm]`, `obstacles`
for `[[obstacle]]` and `fields` for single values).
"""

from sim.scenario.file import BUILTIN, load_scenario, parse_scenario, resolve
from sim.scenario.model import Scenario

__all__ = ["BUILTIN", "Scenario", "load_scenario", "parse_scenario", "resolve"]
