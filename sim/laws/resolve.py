"""Which law a scenario's `[law] name` names: a registered law's entry
(`sim.laws.registry`) or a law file's (`sim.laws.from_file`), and the one line for a
name that names none."""

from __future__ import annotations

from pathlib import Path

from sim.errors import ScenarioError
from sim.json_document import Document
from sim.laws.from_file import FileLawEntry, LawFile
from sim.laws.registry import LawEntry, is_file_law, law_entry, law_names


def resolve_law(
    name: str,
    base: Path,
    src: str,
    sha256: str | None = None,
    user_params: Document | None = None,
) -> LawEntry:
    """The entry of `[law] name`: a registered law's, or a file's (`FILE.py:ClassName`,
    relative to `base`, checked against `sha256` when given). One line naming what is
    wrong: an unknown name, a file law's `params` or `sha256` given with a registered
    law, a file that cannot be read or changed."""
    if not is_file_law(name):
        if name not in law_names():
            raise _unknown(name, src)
        # Both belong to a law from a file: with a registered law they would say nothing.
        for key, given in (("params", user_params), ("sha256", sha256)):
            if given:
                raise ScenarioError(
                    f"{src}: law.{key} is for a law from a file, got it with law.name = "
                    f"{name!r}; allowed with law.name = 'FILE.py:ClassName'"
                )
        return law_entry(name)
    return FileLawEntry.of(LawFile.of(name, base, sha256), dict(user_params or {}), src)


def switch_law(current: LawEntry, name: str, base: Path, src: str) -> LawEntry:
    """The entry of `name` for a scenario whose law's entry is `current`: a law from a file
    takes the scenario's `[law.params]`, the table of the file law it had (a scenario of
    a registered law has none); a registered law takes its own tables."""
    if not is_file_law(name):
        return resolve_law(name, base, src)
    table = current.user_params if isinstance(current, FileLawEntry) else {}
    return FileLawEntry.of(LawFile.of(name, base), dict(table), src)


def agreeing(name: str, entry: LawEntry, src: str) -> LawEntry:
    """The entry of a scenario's `[law] name`: `entry` when it is that law's, the
    registered law's when `name` is one (a scenario made by `dataclasses.replace` with
    another `law`); one line otherwise."""
    if entry.answers_to(name):
        return entry
    if name in law_names():
        return law_entry(name)
    if not is_file_law(name):
        raise _unknown(name, src)
    raise ScenarioError(
        f"{src}: law {name!r} is not the file law the scenario read; allowed: "
        "Scenario.with_law, which reads it"
    )


def _unknown(name: str, src: str) -> ScenarioError:
    """The one line for a `[law] name` that names no law."""
    allowed = ", ".join(law_names())
    return ScenarioError(
        f"{src}: law.name must be one of {allowed} or FILE.py:ClassName, got {name!r}"
    )
