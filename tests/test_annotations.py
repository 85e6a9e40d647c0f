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
MAPPINGS = {
    "dict",
    "Dict",
    "Mapping",
    "MutableMapping",
    "OrderedDict",
    "defaultdict",
    "ChainMap",
    "MappingProxyType",
    "Counter",
}
UNKNOWN = {"Any", "object"}
ALLOWED = "Document"
# The modules that read a file's document, and the one that defines the alias.
READERS = {
    "sim/json_document.py",  # defines it
    "sim/value_checks.py",  # checks a table's keys
    "sim/scenario/file.py",  # the scenario TOML
    "sim/scenario/fields.py",
    "sim/scenario/arm_table.py",
    "sim/scenario/obstacles.py",
    "sim/scenario/spec.py",  # writes the document back (`resolved`)
    "sim/laws/registry.py",  # a law's [law] table
    "sim/laws/resolve.py",
    "sim/laws/from_file.py",  # a law file's namespace and parameters
    "sim/physics/stress.py",  # a report's settings.stress
    "sim/runner.py",  # a report read back by `run --from-report`
    "sim/cli/run.py",
    "benchmarks/browser.py",  # the DevTools protocol's JSON messages
}


def _name(node: ast.expr) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return node.attr
    return None


def _parsed(node: ast.expr) -> ast.expr:
    """A quoted annotation as the expression it quotes; any other node as it is."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        try:
            return ast.parse(node.value, mode="eval").body
        except SyntaxError:
            return node
    return node


def _union(node: ast.expr) -> set[str]:
    """The names of a type and, for a union (`A | B`, `Optional[A]`, `Union[A, B]`), of
    each of its members, quoted parts included."""
    node = _parsed(node)
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.BitOr):
        return _union(node.left) | _union(node.right)
    if isinstance(node, ast.Subscript) and _name(node.value) in {"Optional", "Union"}:
        members = node.slice.elts if isinstance(node.slice, ast.Tuple) else [node.slice]
        return {name for member in members for name in _union(member)}
    return {_name(node)} - {None}  # type: ignore[return-value]


def _untyped(node: ast.expr, aliases: set[str], unknown: set[str]) -> list[str]:
    """The untyped mappings that annotation `node` names: a mapping whose values are of
    a type in `unknown` (alone or in a union), a bare mapping, or an alias of one."""
    node = _parsed(node)
    if isinstance(node, ast.Subscript) and _name(node.value) in MAPPINGS:
        args = node.slice.elts if isinstance(node.slice, ast.Tuple) else [node.slice]
        if len(args) == 2 and _union(args[1]) & unknown:
            return [ast.unparse(node)]
        return [hit for arg in args for hit in _untyped(arg, aliases, unknown)]
    if _name(node) in MAPPINGS:
        return [ast.unparse(node)]
    if isinstance(node, ast.Name) and node.id in aliases:
        return [node.id]
    children = [c for c in ast.iter_child_nodes(node) if isinstance(c, ast.expr)]
    return [hit for child in children for hit in _untyped(child, aliases, unknown)]


def _imported_as(tree: ast.AST, module: str, name: str) -> set[str]:
    """The names `name` of `module` is imported under in `tree`."""
    return {
        alias.asname or alias.name
        for node in ast.walk(tree)
        if isinstance(node, ast.ImportFrom) and node.module == module
        for alias in node.names
        if alias.name == name
    }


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
    """Module-level names bound to a type: `X: TypeAlias = ...`, `X = dict[...]`,
    `X = Y`, `X = Y | None`, or `X = "..."`."""
    out: dict[str, ast.expr] = {}
    for node in getattr(tree, "body", []):
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and node.value:
            if _name(node.annotation) == "TypeAlias":
                out[node.target.id] = node.value
        elif isinstance(node, ast.Assign) and len(node.targets) == 1:
            target = node.targets[0]
            kinds = ast.Subscript | ast.Name | ast.BinOp | ast.Constant
            if isinstance(target, ast.Name) and isinstance(node.value, kinds):
                out[target.id] = node.value
    return out


def untyped_annotations(sources: dict[str, str]) -> list[str]:
    """Each annotation of `sources` (path -> code) that names an untyped mapping or an
    alias of one, as "path: annotation", but `ALLOWED` where `READERS` read documents."""
    trees = {path: ast.parse(code) for path, code in sources.items()}
    unknown = {
        path: UNKNOWN
        | _imported_as(t, "typing", "Any")
        | _imported_as(t, "typing_extensions", "Any")
        for path, t in trees.items()
    }
    allowed = {
        path: {ALLOWED} | _imported_as(t, "sim.json_document", ALLOWED)
        for path, t in trees.items()
    }
    values = {(p, n): v for p, t in trees.items() for n, v in _alias_values(t).items()}
    aliases = {n for names in allowed.values() for n in names} - {ALLOWED}
    while True:  # an alias of an alias is one too
        more = {n for (p, n), v in values.items() if _untyped(v, aliases, unknown[p])} - aliases
        if not more:
            break
        aliases |= more
    found = []
    for path, tree in trees.items():
        ok = allowed[path] if path in READERS else set()
        for (p, name), value in values.items():
            if p == path and name in aliases and name not in ok:
                found += [f"{path}: alias {name} = {ast.unparse(value)}"]
        for annotation in _annotations(tree):
            if any(hit not in ok for hit in _untyped(annotation, aliases, unknown[path])):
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
from collections import OrderedDict
from typing import Any as Whatever, Mapping, Optional, TypeAlias
from sim.json_document import Document as Doc
Loose: TypeAlias = "dict[str, Any]"
Looser = Loose
Maybe = dict[str, Whatever] | None
Quoted = "Mapping[str, object]"
def a(x: dict[str, Any]) -> Mapping[str, object]: ...
def b(*, y: "dict[str, object] | None" = None) -> list[Loose]: ...
def c(v: dict[str, Optional[Any]], u: OrderedDict[str, "Any"], t: dict) -> Mapping: ...
z: Looser
w: dict[str, float]
f: dict[str, Callable[..., Any]]
def d(v: Doc) -> None: ...
"""
    found = untyped_annotations({"sim/studies/x.py": code})
    assert found == [
        "sim/studies/x.py: alias Loose = 'dict[str, Any]'",
        "sim/studies/x.py: alias Looser = Loose",
        "sim/studies/x.py: alias Maybe = dict[str, Whatever] | None",
        "sim/studies/x.py: alias Quoted = 'Mapping[str, object]'",
        "sim/studies/x.py: dict[str, Any]",
        "sim/studies/x.py: Mapping[str, object]",
        "sim/studies/x.py: 'dict[str, object] | None'",
        "sim/studies/x.py: list[Loose]",
        "sim/studies/x.py: dict[str, Optional[Any]]",
        "sim/studies/x.py: OrderedDict[str, 'Any']",
        "sim/studies/x.py: dict",
        "sim/studies/x.py: Mapping",
        "sim/studies/x.py: Looser",
        "sim/studies/x.py: Doc",
    ]
    # The document's alias, under any name, is allowed where a file is read, and only there.
    assert (
        untyped_annotations(
            {"sim/runner.py": "from sim.json_document import Document as Doc\nx: Doc"}
        )
        == []
    )


def test_no_annotation_holds_an_untyped_mapping_but_a_read_files_document() -> None:
    sources = _sources()
    assert "sim/json_document.py" in sources and len(sources) > 100
    assert untyped_annotations(sources) == []
