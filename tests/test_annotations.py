"""Results are typed: no annotation of the code holds a mapping of unknown values, but the
document of a file being read.

An `ast` walk over controller/, sim/ and benchmarks/ reads every annotation (arguments,
returns, variables, dataclass fields, type aliases, quoted or not) and finds those that
name a mapping of `Any` or `object` values (`dict[str, Any]`, `Mapping[str, Any]`,
`dict[str, object]`, `Mapping[str, object]`, their `typing` spellings) or an alias of one.
The one alias allowed is `sim.json_document.Document`, and only in the modules that read
a TOML or JSON file (`READERS`): results are dataclasses (`sim.json_document`).
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("controller", "sim", "benchmarks")
MAPPINGS = {"dict", "Dict", "Mapping", "MutableMapping"}
UNKNOWN = {"Any", "object"}
ALLOWED = "Document"
# The modules that read a file's document, and the one that defines the alias.
READERS = {
    "sim/json_document.py",  # defines it
    "sim/value_checks.py",  # checks a table's keys
    "sim/scenario/file.py",  # the scenario TOML
    "sim/scenario/fields.py",
    "sim/scenario/obstacles.py",
    "sim/scenario/spec.py",  # writes the document back (`resolved`)
    "sim/laws/registry.py",  # a law's [law] table
    "sim/laws/resolve.py",
    "sim/laws/from_file.py",  # a law file's namespace and parameters
    "sim/physics/stress.py",  # a report's settings.stress
    "sim/runner.py",  # a report read back by `run --from-report`
    "sim/cli/run.py",
}


def _name(node: ast.expr) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return node.attr
    return None


def _untyped(node: ast.expr, aliases: set[str]) -> list[str]:
    """The untyped mappings and aliases of them that annotation `node` names."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        try:
            node = ast.parse(node.value, mode="eval").body
        except SyntaxError:
            return []
    found = []
    for sub in ast.walk(node):
        if isinstance(sub, ast.Constant) and isinstance(sub.value, str) and sub is not node:
            found += _untyped(sub, aliases)
        elif isinstance(sub, ast.Subscript) and _name(sub.value) in MAPPINGS:
            args = sub.slice.elts if isinstance(sub.slice, ast.Tuple) else []
            if len(args) == 2 and _name(args[1]) in UNKNOWN:
                found.append(ast.unparse(sub))
        elif isinstance(sub, ast.Name) and sub.id in aliases:
            found.append(sub.id)
    return found


def _annotations(tree: ast.AST) -> list[ast.expr]:
    out: list[ast.expr] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            a = node.args
            every = [*a.posonlyargs, *a.args, *a.kwonlyargs, a.vararg, a.kwarg]
            out += [arg.annotation for arg in every if arg is not None and arg.annotation]
            out += [node.returns] if node.returns is not None else []
        elif isinstance(node, ast.AnnAssign):
            out.append(node.annotation)
    return out


def _alias_values(tree: ast.AST) -> dict[str, ast.expr]:
    """Module-level names bound to a type: `X: TypeAlias = ...`, `X = dict[...]` or
    `X = Y`."""
    out: dict[str, ast.expr] = {}
    for node in getattr(tree, "body", []):
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and node.value:
            if _name(node.annotation) == "TypeAlias":
                out[node.target.id] = node.value
        elif isinstance(node, ast.Assign) and len(node.targets) == 1:
            target = node.targets[0]
            if isinstance(target, ast.Name) and isinstance(node.value, ast.Subscript | ast.Name):
                out[target.id] = node.value
    return out


def untyped_annotations(sources: dict[str, str]) -> list[str]:
    """Each annotation of `sources` (path -> code) that names an untyped mapping or an
    alias of one, as "path: annotation", but `ALLOWED` where `READERS` read documents."""
    trees = {path: ast.parse(code) for path, code in sources.items()}
    values = {(p, n): v for p, t in trees.items() for n, v in _alias_values(t).items()}
    aliases: set[str] = set()
    while True:  # an alias of an alias is one too
        more = {n for (_, n), v in values.items() if _untyped(v, aliases)} - aliases
        if not more:
            break
        aliases |= more
    found = []
    for path, tree in trees.items():
        for (p, name), value in values.items():
            if p == path and name in aliases and not (name == ALLOWED and path in READERS):
                found += [f"{path}: alias {name} = {ast.unparse(value)}"]
        for annotation in _annotations(tree):
            for hit in _untyped(annotation, aliases):
                if not (hit == ALLOWED and path in READERS):
                    found.append(f"{path}: {ast.unparse(annotation)}")
    return found


def _sources() -> dict[str, str]:
    return {
        str(path.relative_to(ROOT)): path.read_text(encoding="utf-8")
        for package in PACKAGES
        for path in sorted((ROOT / package).rglob("*.py"))
    }


def test_the_walk_finds_every_spelling_of_an_untyped_mapping_and_its_aliases() -> None:
    code = """
from typing import Any, Mapping, TypeAlias
Loose: TypeAlias = "dict[str, Any]"
Looser = Loose
def a(x: dict[str, Any]) -> Mapping[str, object]: ...
def b(*, y: "dict[str, object] | None" = None) -> list[Loose]: ...
z: Looser
w: dict[str, float]
def c(v: Document) -> None: ...
"""
    found = untyped_annotations({"sim/studies/x.py": code})
    assert found == [
        "sim/studies/x.py: alias Loose = 'dict[str, Any]'",
        "sim/studies/x.py: alias Looser = Loose",
        "sim/studies/x.py: dict[str, Any]",
        "sim/studies/x.py: Mapping[str, object]",
        "sim/studies/x.py: 'dict[str, object] | None'",
        "sim/studies/x.py: list[Loose]",
        "sim/studies/x.py: Looser",
    ]
    # `Document` is an alias only where it is defined as one: here, once it is.
    defined = {"sim/json_document.py": 'Document: TypeAlias = "dict[str, Any]"'}
    assert untyped_annotations({**defined, "sim/studies/x.py": code})[-1].endswith("Document")


def test_no_annotation_holds_an_untyped_mapping_but_a_read_files_document() -> None:
    sources = _sources()
    assert "sim/json_document.py" in sources and len(sources) > 100
    assert untyped_annotations(sources) == []
