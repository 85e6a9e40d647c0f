"""Control laws by name: the registry, the built-ins and a user's law from a file.

`law_entry(name)` gives a registered law (`lyapunov`, `cbf`, `apf`); `FILE.py:ClassName`
names a user's class (`sim.laws.from_file`). Imports `controller` and `sim`'s shared
modules only: the scenario builds its law here, and nothing here knows a scenario.
"""

from sim.laws import builtin as _builtin  # noqa: F401  (registers the built-ins)
from sim.laws.registry import LawEntry, LawSetup, is_law_name, law_entry, law_names, register
from sim.laws.resolve import agreeing, resolve_law, switch_law

__all__ = [
    "LawEntry",
    "LawSetup",
    "agreeing",
    "is_law_name",
    "law_entry",
    "law_names",
    "register",
    "resolve_law",
    "switch_law",
]
