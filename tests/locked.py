"""What `uv.lock` pins for this machine, and whether the environment holds exactly that.

`make` runs it twice: `python tests/locked.py uv` prints uv's own pin with the lock's
hashes, for pip to install uv into a new environment (uv then installs the rest of the
lock); `python tests/locked.py check` prints one line and exits 1 when an installed
package is not the locked one (one upgraded by hand), so that `make test` says so before
anything else runs. `tests/test_lock.py` checks the same comparison.

Only the standard library is needed for `uv` (it runs before the environment exists);
`check` evaluates the lock's markers with `packaging`, which the lock installs.
"""

from __future__ import annotations

import re
import sys
import tomllib
from collections.abc import Iterable, Mapping
from importlib import metadata
from pathlib import Path
from typing import Any

LOCK = Path(__file__).resolve().parent.parent / "uv.lock"
# The extras `make` installs (`uv sync --extra dev`).
EXTRAS = ("dev",)


def normalized(name: str) -> str:
    """A distribution's name as the lock and PEP 503 write it."""
    return re.sub(r"[-_.]+", "-", name).lower()


def packages(lock: Path = LOCK) -> list[dict[str, Any]]:
    """The lock's `[[package]]` tables."""
    with lock.open("rb") as handle:
        return list(tomllib.load(handle)["package"])


def uv_requirement(lock: Path = LOCK) -> str:
    """uv's locked version with the hash of every file of it in the lock, one line in
    pip's requirements format (`--require-hashes`)."""
    (uv,) = (p for p in packages(lock) if p["name"] == "uv")
    files = [*uv.get("wheels", []), *([uv["sdist"]] if "sdist" in uv else [])]
    return " ".join([f"uv=={uv['version']}", *(f"--hash={f['hash']}" for f in files)])


def expected(
    lock: Path = LOCK,
    extras: Iterable[str] = EXTRAS,
    environment: Mapping[str, str] | None = None,
) -> dict[str, str]:
    """Every distribution the lock installs here, name to version: the project and what it
    needs with `extras`, its markers evaluated for this interpreter and platform (or for
    `environment`, PEP 508's marker variables)."""
    from packaging.markers import Marker

    def applies(dependency: Mapping[str, Any], extra: str = "") -> bool:
        marker = dependency.get("marker")
        values = {**(environment or {}), "extra": extra}
        return marker is None or Marker(marker).evaluate(values)

    tables = packages(lock)
    by_name: dict[str, list[dict[str, Any]]] = {}
    for p in tables:
        by_name.setdefault(p["name"], []).append(p)

    def table(dependency: Mapping[str, Any]) -> dict[str, Any]:
        found = by_name[dependency["name"]]
        if len(found) > 1:  # the lock forks it by marker: each dependency names its version
            (one,) = (p for p in found if p["version"] == dependency["version"])
            return one
        return found[0]

    (root,) = (p for p in tables if p.get("source", {}).get("editable") == ".")
    wanted: dict[str, str] = {}
    todo: list[tuple[dict[str, Any], tuple[str, ...]]] = [(root, tuple(extras))]
    seen: set[tuple[str, str, tuple[str, ...]]] = set()
    while todo:
        p, with_extras = todo.pop()
        key = (p["name"], p["version"], with_extras)
        if key in seen:
            continue
        seen.add(key)
        wanted[p["name"]] = p["version"]
        dependencies = [d for d in p.get("dependencies", []) if applies(d)]
        for extra in with_extras:
            optional = p.get("optional-dependencies", {}).get(extra, [])
            dependencies += [d for d in optional if applies(d, extra)]
        todo += [(table(d), tuple(d.get("extra", ()))) for d in dependencies]
    return wanted


def installed() -> dict[str, str]:
    """Every distribution on this interpreter's path, name to version (where a name is
    found twice, the one first on the path: the one that imports)."""
    found: dict[str, str] = {}
    for d in metadata.distributions():
        name = d.metadata["Name"]
        # A dist-info without its METADATA (an install cut short) names nothing.
        found.setdefault(normalized(name) if name else "(a dist-info without a name)", d.version)
    return found


def differences(wanted: Mapping[str, str], have: Mapping[str, str]) -> list[str]:
    """What `have` holds other than `wanted`, a phrase each, sorted by name."""
    found = []
    for name in sorted(wanted.keys() | have.keys()):
        locked, present = wanted.get(name), have.get(name)
        if present is None:
            found.append(f"{name} {locked} is locked but not installed")
        elif locked is None:
            found.append(f"{name} {present} is installed but not in the lock")
        elif present != locked:
            found.append(f"{name} {present} is installed, the lock has {locked}")
    return found


def main(argv: list[str]) -> int:
    if argv == ["uv"]:
        print(uv_requirement())
        return 0
    if argv != ["check"]:
        print("usage: python tests/locked.py uv|check", file=sys.stderr)
        return 2
    found = differences(expected(), installed())
    if found:
        print(
            f"the environment is not uv.lock's: {'; '.join(found)}; allowed: the locked "
            "versions (`make sync` puts them back)",
            file=sys.stderr,
        )
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
