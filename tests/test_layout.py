"""The layout: no import circles, each folder imports only what it may, small modules.

The imports are read with `ast` from the source (every `import` statement, at module
level or inside a function, and every string that is a project module's whole dotted
name, which `importlib.import_module` may import: the command line's registry), so
`pytest tests/test_layout.py` is the check anyone can run.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("controller", "sim", "benchmarks")
# Lines of a module of the package (controller/, sim/), and of a benchmark's.
MAX_LINES = {"controller": 400, "sim": 400, "benchmarks": 500}

# Folder -> project modules (prefixes) and outside packages it must not import.
FORBIDDEN = {
    "controller": ("sim", "benchmarks", "mujoco", "scipy", "matplotlib", "argparse"),
    # The benchmarks measure the package from outside it (`make bench`), as NumPy's do.
    "sim": ("benchmarks",),
    "sim.physics": ("sim.integrate", "sim.studies", "sim.outputs", "sim.cli", "sim.runner"),
    "sim.integrate": ("sim.physics", "sim.studies", "sim.outputs", "sim.cli", "mujoco"),
    "sim.outputs": ("sim.studies", "sim.cli", "sim.runner"),
    "sim.studies": ("sim.cli",),
    "sim.laws": (
        "sim.scenario",
        "sim.physics",
        "sim.integrate",
        "sim.studies",
        "sim.outputs",
        "sim.cli",
        "sim.runner",
        "mujoco",
        "scipy",
    ),
}


def _modules() -> dict[str, Path]:
    found = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            found[".".join(parts)] = path
    return found


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """Every module `name` imports: project modules resolved, others by top-level name."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            out.add(base)
            # `from sim.cli import run` imports the module sim.cli.run.
            out.update(f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in MODULES)
        elif isinstance(node, ast.Constant) and node.value in MODULES and "." in node.value:
            out.add(node.value)  # a dotted name; a bare "sim" is more often a word
    return {m for m in out if m in MODULES} | {m.split(".")[0] for m in out if m not in MODULES}


# A package's __init__ that imports its own submodules is no circle: self-edges are left out.
GRAPH = {name: (_imports(name, path) & set(MODULES)) - {name} for name, path in MODULES.items()}


def _circles() -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    circles = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in GRAPH[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    return circles


def test_the_import_graph_reads_the_project() -> None:
    """The walk finds the modules and their edges (a broken walk would find no circle)."""
    assert {"sim.physics.loop", "sim.cli", "controller.laws.lyapunov"} <= set(MODULES)
    assert "sim.physics.setup" in GRAPH["sim.physics.loop"]
    assert "sim.cli.run" in GRAPH["sim.cli"]


def test_a_circle_would_be_found() -> None:
    """The circle finder reports a circle when one is added to the graph."""
    GRAPH["sim.errors"].add("sim.cli")
    try:
        assert _circles()
    finally:
        GRAPH["sim.errors"].discard("sim.cli")


def test_no_module_imports_itself_back_through_others() -> None:
    """The import graph of controller/ and sim/ has no circle."""
    assert _circles() == []


def _folder(name: str) -> str:
    """sim.physics.loop -> sim.physics; sim.runner -> sim.runner (a module of sim/ itself)."""
    parts = name.split(".")
    return (
        ".".join(parts[:2]) if len(parts) > 2 or (len(parts) == 2 and _is_package(name)) else name
    )


def _is_package(name: str) -> bool:
    return MODULES[name].name == "__init__.py"


def test_no_folder_imports_itself_back_through_others() -> None:
    """Folded to folders (sim.physics, sim.scenario, ...), the imports have no circle either."""
    folders: dict[str, set[str]] = {}
    for name, imported in GRAPH.items():
        src = _folder(name)
        folders.setdefault(src, set()).update(_folder(i) for i in imported if _folder(i) != src)
    seen: dict[str, int] = {}  # 1: on the current path, 2: done

    def walk(node: str, path: list[str]) -> list[str] | None:
        seen[node] = 1
        for nxt in sorted(folders.get(node, ())):
            if seen.get(nxt) == 1:
                return [*path, node, nxt]
            if nxt not in seen and (found := walk(nxt, [*path, node])):
                return found
        seen[node] = 2
        return None

    circles = [c for n in sorted(folders) if n not in seen and (c := walk(n, []))]
    assert circles == []


@pytest.mark.parametrize("folder", sorted(FORBIDDEN))
def test_each_folder_imports_only_what_it_may(folder: str) -> None:
    """controller/ knows nothing of sim/ or MuJoCo; physics/ nothing of studies or outputs."""
    bad = {
        (name, imported)
        for name, path in MODULES.items()
        if name == folder or name.startswith(folder + ".")
        for imported in _imports(name, path)
        for prefix in FORBIDDEN[folder]
        if imported == prefix or imported.startswith(prefix + ".")
    }
    assert bad == set()


def test_only_the_command_lines_know_argparse() -> None:
    """argparse is imported by sim.cli and its command modules, and by the benchmarks'
    command line, nowhere else."""
    users = {name for name, path in MODULES.items() if "argparse" in _imports(name, path)}
    assert "benchmarks.cli" in users
    users.discard("benchmarks.cli")
    assert users and all(name == "sim.cli" or name.startswith("sim.cli.") for name in users)


def test_every_module_is_small_and_says_what_it_holds() -> None:
    """No module of controller/ or sim/ over 400 lines, none of benchmarks/ over 500;
    each has a docstring naming its concept."""
    long = {n: len(p.read_text().splitlines()) for n, p in MODULES.items()}
    assert {n: k for n, k in long.items() if k > MAX_LINES[n.split(".")[0]]} == {}
    undocumented = {
        n for n, p in MODULES.items() if ast.get_docstring(ast.parse(p.read_text())) is None
    }
    assert undocumented == set()


# What would tell one law from another: the built-in laws' classes and tables, the
# kinds the loop once branched on, a law's origin.
LAW_KINDS = {
    "LyapunovController",
    "CbfFilter",
    "PotentialFieldLaw",
    "FileLaw",
    "LawTable",
    "CbfTable",
    "LYAPUNOV",
    "CBF",
    "IN_PYTHON",
    "law_file",
    "is_file_law",
}


def _names_in(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Name):
            names.add(node.id)
        elif isinstance(node, ast.Attribute):
            names.add(node.attr)
        elif isinstance(node, ast.alias):
            names.add(node.asname or node.name.rpartition(".")[2])
    return names


def test_the_physics_loop_knows_no_law_kind() -> None:
    """sim/physics/ calls a law through its kernel and its `ControlLaw` methods only: no
    law's class or table, no kind constant, nothing of where a law came from."""
    found = {
        str(path.relative_to(ROOT)): sorted(_names_in(path) & LAW_KINDS)
        for path in sorted((ROOT / "sim" / "physics").glob("*.py"))
    }
    assert {path: names for path, names in found.items() if names} == {}


def test_a_law_kind_in_the_physics_loop_would_be_found(tmp_path: Path) -> None:
    path = tmp_path / "m.py"
    path.write_text("from controller.laws.base import LawTable\nif kind == CBF: pass\n")
    assert _names_in(path) & LAW_KINDS == {"LawTable", "CBF"}


MAX_FUNCTION = 120


def test_no_function_of_the_package_is_over_120_lines() -> None:
    """controller/ and sim/ read as stages: each function, docstring included, fits a
    screen or two."""
    long = {}
    for name, path in MODULES.items():
        if name.startswith("benchmarks"):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                lines = (node.end_lineno or node.lineno) - node.lineno + 1
                if lines > MAX_FUNCTION:
                    long[f"{name}:{node.name}"] = lines
    assert long == {}


# What would tell a law from a file from a registered one.
LAW_ORIGIN = {"law_file", "is_file_law", "FileLaw", "LawFile", "FileLawEntry", "user_params"}


def test_no_module_outside_sim_laws_asks_where_a_law_came_from() -> None:
    """A file law is resolved into an entry as a registered law is (`sim.laws`): outside
    sim/laws/ no module names a law file, its class or its table, or asks whether a name
    is a file's."""
    found = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            if path.is_relative_to(ROOT / "sim" / "laws"):
                continue
            names = _names_in(path) & LAW_ORIGIN
            if names:
                found[str(path.relative_to(ROOT))] = sorted(names)
    assert found == {}


def _kinds_named(path: Path, kinds: frozenset[str], classes: frozenset[str]) -> set[str]:
    """The obstacle kinds a module names: a kind's class (or its module) imported or
    used, or a string that is exactly a kind's name."""
    found = _names_in(path) & classes
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in kinds:
            found.add(repr(node.value))
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith(
            tuple(f"controller.obstacles.{k}" for k in kinds)
        ):
            found.add(node.module or "")
    return found


def test_no_module_outside_the_obstacle_package_names_a_kind() -> None:
    """Every layer asks an obstacle's class (`controller.obstacles.kind`): outside
    controller/obstacles/ no module of controller/, sim/ or benchmarks/ names a kind's
    class, imports a kind's module or spells a kind's name."""
    from controller.obstacles import kind_named, kinds

    names = frozenset(kinds())
    classes = frozenset(kind_named(k).__name__ for k in names)
    package = ROOT / "controller" / "obstacles"
    found = {
        name: sorted(_kinds_named(path, names, classes))
        for name, path in MODULES.items()
        if package not in path.parents
    }
    assert {name: kinds for name, kinds in found.items() if kinds} == {}


def test_a_kind_named_outside_the_obstacle_package_would_be_found(tmp_path: Path) -> None:
    path = tmp_path / "m.py"
    path.write_text(
        "from controller.obstacles.box import BOX_A\nfrom controller.obstacles import Disc\n"
        "kind = 'box'\n"
    )
    found = _kinds_named(path, frozenset({"box", "disc"}), frozenset({"Box", "Disc"}))
    assert found == {"Disc", "'box'", "controller.obstacles.box"}
