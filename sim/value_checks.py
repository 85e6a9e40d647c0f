"""The checks of a value read from a file or a flag: finite, positive, whole, within a
cap, a table's keys known, an existing folder; each failure one line naming the value and
what is allowed."""

from __future__ import annotations

import difflib
import math
from collections.abc import Collection
from pathlib import Path

from sim.errors import OptionError, ScenarioError, SimError
from sim.json_document import Document


def is_number(value: object) -> bool:
    """True for a finite int or float (bool excluded: TOML's `true` is no number).

    An int too large for a float (TOML allows 400 digits) is no finite number either.
    """
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def is_positive(value: object) -> bool:
    """True for a finite number > 0."""
    return is_number(value) and value > 0  # type: ignore[operator]


def is_whole(value: object, smallest: int) -> bool:
    """True for an int (bool excluded) >= `smallest`."""
    return isinstance(value, int) and not isinstance(value, bool) and value >= smallest


def require_positive(name: str, value: object, error: type[Exception] = SimError) -> float:
    """`value` as a float, or `error` saying in one line that it must be a number > 0."""
    if not is_positive(value):
        raise error(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)  # type: ignore[arg-type]


def over_cap(count: float, cap: float) -> str:
    """`count`, over `cap`, as a message shows it: to three digits, or as given where
    rounded it would look allowed."""
    shown = f"{count:.3g}"
    return repr(count) if float(shown) <= cap else shown


def require_at_most(what: str, count: float, cap: float, unit: str) -> None:
    """OptionError, with the estimate, when a request's size `count` exceeds `cap`."""
    if not count <= cap:
        shown = over_cap(count, cap)
        amount = f"{shown} {unit}" if unit else shown
        raise OptionError(f"{what}: {amount}; allowed: at most {cap:.3g}")


def require_whole(
    name: str, value: object, smallest: int, error: type[Exception] = SimError
) -> int:
    """`value` as an int, or `error` saying in one line that it must be whole, >= smallest."""
    if not is_whole(value, smallest):
        raise error(f"{name} must be a whole number >= {smallest}, got {value!r}")
    return int(value)  # type: ignore[call-overload]


def check_keys(
    table: Document,
    schema: Collection[str],
    where: str,
    src: str,
    error: type[Exception] = ScenarioError,
) -> None:
    """Every key of `table` is one of `schema`'s; else the closest one is suggested."""
    for key in table:
        if key not in schema:
            close = difflib.get_close_matches(key, list(schema), n=1)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            allowed = ", ".join(schema)
            raise error(f"{src}: unknown key {quote(where + key)}{hint} (allowed: {allowed})")


def quote(text: str) -> str:
    """'text' in quotes, or its repr when it holds a newline or another control character,
    so that a message that shows it stays on one line."""
    return f"'{text}'" if text.isprintable() else repr(text)


def require_folder(folder: Path, label: str, error: type[Exception] = SimError) -> None:
    """Nothing when `folder` is an existing folder; else `error` in one line that tells a
    missing folder from something else in its place (a file)."""
    if not folder.is_dir():
        what = "is not a folder" if folder.exists() else "does not exist"
        raise error(f"{label} {quote(str(folder))} {what}; allowed: an existing folder")
