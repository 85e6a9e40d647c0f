"""The checks of one field of a scenario file: numbers, lists of numbers, required keys.

Each refuses with a `ScenarioError` of one line naming the file (`src`), the field as
the file spells it (`arm.lengths[1]`, `obstacle[0].radius`) and what is allowed; the
file's tables (`sim.scenario.file`) and its obstacles (`sim.scenario.obstacles`) are
read with them, and its keys with `sim.value_checks.check_keys`.
"""

from __future__ import annotations

from typing import Any

from sim.errors import ScenarioError
from sim.json_document import Document
from sim.value_checks import is_number


def number(value: Any, field: str, src: str, positive: bool = False) -> float:
    """A finite TOML integer or float (> 0 when `positive`), as a float."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(f"{src}: {field} must be a number, got {value!r}")
    if not is_number(value):
        shown = (
            repr(value) if isinstance(value, float) else f"an integer of {len(str(value))} digits"
        )
        raise ScenarioError(f"{src}: {field} must be finite, got {shown}")
    if positive and value <= 0:
        raise ScenarioError(f"{src}: {field} must be > 0, got {value!r}")
    return float(value)


def numbers(value: Any, count: int, field: str, src: str, what: str) -> tuple[float, ...]:
    """A list of `count` numbers, `what` saying what they are (one per joint, ...)."""
    if not isinstance(value, list) or len(value) != count:
        raise ScenarioError(
            f"{src}: {field} must be a list of {count} numbers ({what}), got {value!r}"
        )
    return tuple(number(v, f"{field}[{i}]", src) for i, v in enumerate(value))


def require(table: Document, key: str, where: str, src: str) -> Any:
    """The value of a field the table must have."""
    if key not in table:
        raise ScenarioError(f"{src}: missing field '{where}.{key}'")
    return table[key]
