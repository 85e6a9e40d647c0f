"""JSON values: one writer from results to JSON, and one name for a document read back.

Every report is a frozen dataclass, written by `json_value` and nothing else.

A dataclass becomes a JSON object of its fields, in the order they are declared; a
mapping an object of its entries (keys are text); a list or tuple an array; a NumPy
scalar or array the Python values it holds. What a field's metadata says bends that
rule, one key each, so that a report keeps the layout and units its readers know:

- `named(key)`: written under `key`, not the field's name;
- `INLINE`: its own fields (a dataclass's) or entries (a mapping's) written in the
  parent, where it stands;
- `OMIT_NONE` / `OMIT_EMPTY`: left out when None / when None or an empty container;
- `SKIP`: held for the caller (a trajectory to draw), never written;
- `TIME`: a float rounded to 1 ns (times that are sums of steps carry rounding noise).

`sim.outputs.files.write_json` puts `SCHEMA_VERSION` first in every report file; a
report without it was written by a version before the key (`READABLE_SCHEMAS`). A TOML
or JSON file read back is a `Document` until its checks have made typed values of it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sized
from typing import TYPE_CHECKING, Any, TypeAlias

import numpy as np

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

# What `run --from-report` reads: 1 is a report written before the key existed.
SCHEMA_VERSION = 2
READABLE_SCHEMAS = (1, 2)

JsonValue: TypeAlias = "bool | int | float | str | list[JsonValue] | dict[str, JsonValue] | None"
JsonObject: TypeAlias = "dict[str, JsonValue]"
# The one mapping of unknown values the code may hold: a TOML or JSON document as a file
# holds it, read before its checks or written back (a scenario resolved, a law's table);
# tests/test_annotations.py counts every other.
Document: TypeAlias = "dict[str, Any]"

_KEY = "json_key"
_INLINE = "json_inline"
_OMIT = "json_omit"
_SKIP = "json_skip"
_DECIMALS = "json_decimals"

# Dicts, not read-only mappings, so that two combine with `|`; `field` copies them.
INLINE: dict[str, bool] = {_INLINE: True}
OMIT_NONE: dict[str, str] = {_OMIT: "none"}
OMIT_EMPTY: dict[str, str] = {_OMIT: "empty"}
SKIP: dict[str, bool] = {_SKIP: True}
TIME: dict[str, int] = {_DECIMALS: 9}


def named(key: str) -> dict[str, str]:
    """Field metadata: the field is written under `key`."""
    return {_KEY: key}


def json_value(value: object) -> JsonValue:
    """`value` as JSON values (module docstring).

    Raises:
        TypeError: A value JSON has no form for (a set, a path, an object that is not a
            dataclass), or a mapping key that is not text.
    """
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return json_object(value)
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, np.ndarray | np.generic):
        return json_value(value.tolist())
    if isinstance(value, Mapping):
        out: JsonObject = {}
        for key, item in value.items():
            if not isinstance(key, str):
                raise TypeError(f"a JSON object's keys are text, got {key!r}")
            out[key] = json_value(item)
        return out
    if isinstance(value, list | tuple):
        return [json_value(item) for item in value]
    raise TypeError(f"no JSON form for {type(value).__name__}: {value!r}")


def json_object(result: DataclassInstance) -> JsonObject:
    """A dataclass instance as a JSON object, its fields in order (module docstring).

    Raises:
        TypeError: A value JSON has no form for, or an `INLINE` field that holds no
            object to write in place.
    """
    out: JsonObject = {}
    for f in dataclasses.fields(result):
        meta = f.metadata
        value = getattr(result, f.name)
        if meta.get(_SKIP):
            continue
        omit = meta.get(_OMIT)
        if value is None and omit is not None:
            continue
        if omit == "empty" and isinstance(value, Sized) and len(value) == 0:
            continue
        if meta.get(_INLINE):
            inner = json_value(value)
            if not isinstance(inner, dict | None):  # None: nothing to write in place
                raise TypeError(f"{f.name} is written in place, but holds no object: {value!r}")
            out.update(inner or {})
            continue
        decimals = meta.get(_DECIMALS)
        if decimals is not None and value is not None:
            value = _rounded(value, decimals)
        out[meta.get(_KEY, f.name)] = json_value(value)
    return out


def _rounded(value: object, decimals: int) -> object:
    if isinstance(value, int | float) and not isinstance(value, bool):
        return round(float(value), decimals)
    if isinstance(value, Mapping):
        return {k: None if v is None else _rounded(v, decimals) for k, v in value.items()}
    return value
