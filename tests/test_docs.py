"""The front door: the README, the documentation's links and paths, the console script.

The site itself is built by `mkdocs build --strict` in `make test` (broken links and
anchors, missing pages and API names that no longer exist fail it); these tests cover
what MkDocs does not see: the README, the repository's paths in code spans and
docstrings, and the commands the README shows.
"""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from sim.cli import COMMANDS, build_parser
from sim.folders import ROOT

README = ROOT / "README.md"
DOCS = sorted((ROOT / "docs").glob("*.md"))
# Every text the project writes for a reader: pages, docstrings and comments, models.
TEXTS = [
    README,
    *DOCS,
    ROOT / "mkdocs.yml",
    ROOT / "Makefile",
    ROOT / "pyproject.toml",
    *sorted((ROOT / "controller").rglob("*.py")),
    *sorted((ROOT / "sim").rglob("*.py")),
    *sorted((ROOT / "models").rglob("*.toml")),
    *sorted((ROOT / "models").rglob("*.xml")),
]
MARKDOWN_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
CODE_SPAN = re.compile(r"`([^`\n]+)`")
URL = re.compile(r"\bhttps?://")
# A path into the repository's own folders, as prose names files: `sim/limits.py`,
# `tests/test_layout.py::test_name`, `controller/laws/cbf.py:154`.
REPO_PATH = re.compile(r"^(?:controller|sim|models|tests|docs)/[\w./-]+")


def inside(path: Path) -> bool:
    return path.resolve().is_relative_to(ROOT.resolve())


def markdown_links(path: Path) -> list[str]:
    return [m.group(1) for m in MARKDOWN_LINK.finditer(path.read_text())]


def test_the_readme_is_a_front_page_of_at_most_200_lines() -> None:
    assert len(README.read_text().splitlines()) <= 200


@pytest.mark.parametrize("path", [README, *DOCS], ids=lambda p: p.name)
def test_every_relative_link_of_a_page_is_a_file_of_the_repository(path: Path) -> None:
    """A link resolves against its page's folder to a file that exists, inside the
    repository; links leaving it (a URL, an absolute path) are refused."""
    links = markdown_links(path)
    assert links or path.name == "api.md", "a page links to the rest of the site"
    for link in links:
        assert not URL.match(link), f"{path.name}: {link} leaves the repository"
        target = link.split("#", 1)[0]
        if not target:  # an anchor on the same page: mkdocs checks those
            continue
        assert not target.startswith("/"), f"{path.name}: {link} is absolute"
        resolved = path.parent / target
        assert inside(resolved), f"{path.name}: {link} leaves the repository"
        assert resolved.is_file(), f"{path.name}: {link} names no file"


@pytest.mark.parametrize("path", TEXTS, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_text_of_the_repository_points_outside_it(path: Path) -> None:
    """No URL, and every `../` path resolves inside the repository from the root and
    from the file's own folder (a page of docs/ links from its folder only, as its
    readers resolve it); a repository path in a code span names a file or folder that
    exists."""
    text = path.read_text()
    assert not URL.search(text), f"{path.relative_to(ROOT)} holds a URL"
    bases = [path.parent] if path in DOCS else [ROOT, path.parent]
    for match in re.finditer(r"(?:\.\./)+[\w.-]*", text):
        for base in bases:
            assert inside(base / match.group()), (
                f"{path.relative_to(ROOT)}: {match.group()} leaves the repository"
            )
    for span in CODE_SPAN.findall(text):
        found = REPO_PATH.match(span)
        if found and not re.search(r"[*{}<>]|NAME|[A-Z]{3,}", span):
            name = re.split(r"::|:\d", found.group())[0].rstrip(".,")
            assert (ROOT / name).exists(), f"{path.relative_to(ROOT)}: `{span}` names no file"


def readme_commands() -> list[list[str]]:
    """Each command line of the README's code blocks that runs the project."""
    blocks = re.findall(r"```(?:\w+)?\n(.*?)```", README.read_text(), flags=re.S)
    indented = re.findall(r"(?m)^ {4}(\S.*)$", README.read_text())
    lines = [line for block in blocks for line in block.splitlines()] + indented
    commands = []
    for line in lines:
        if not line.startswith(("lyapunov-arm ", "python -m sim ")):
            continue
        words = shlex.split(line.split("#", 1)[0])
        if words[:1] == ["lyapunov-arm"]:
            commands.append(words[1:])
        elif words[:3] == ["python", "-m", "sim"]:
            commands.append(words[3:])
    return commands


def test_every_command_the_readme_shows_parses(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The parser takes each command as written, from a folder of its own (as a newcomer
    would type it), and its `--help` answers."""
    monkeypatch.chdir(tmp_path)
    commands = readme_commands()
    assert len(commands) >= 3
    for words in commands:
        build_parser().parse_args(words)
        with pytest.raises(SystemExit) as leaving:
            build_parser().parse_args([words[0], "--help"])
        assert leaving.value.code == 0


def test_every_make_target_the_readme_names_exists() -> None:
    targets = set(re.findall(r"(?m)^([a-z]+):", (ROOT / "Makefile").read_text()))
    named = set(re.findall(r"`make ([a-z]+)`", README.read_text()))
    named |= set(re.findall(r"(?m)^ {4}make ([a-z]+)", README.read_text()))
    assert {"demo", "test", "docs"} <= named
    assert named <= targets


def test_the_console_script_and_python_m_sim_offer_the_same_commands() -> None:
    script = Path(sys.executable).parent / "lyapunov-arm"
    assert script.is_file(), "pip install -e . declares the console script"

    def commands(argv: list[str]) -> tuple[str, list[str]]:
        done = subprocess.run([*argv, "--help"], capture_output=True, text=True, check=True)
        usage = done.stdout.split("\n\n", 1)[0]
        return re.sub(r"\s+", " ", usage), re.findall(r"(?m)^    ([a-z-]+) ", done.stdout)

    script_usage, script_commands = commands([str(script)])
    module_usage, module_commands = commands([sys.executable, "-m", "sim"])
    assert script_commands == module_commands
    assert script_commands == list(COMMANDS)
    assert script_usage.startswith("usage: lyapunov-arm ")
    assert script_usage.replace("lyapunov-arm", "python -m sim") == module_usage


OBSTACLE_TABLES = {  # the obstacles page's example tables: the obstacles each row reports
    "scenario2-pillar": ("pillar",),
    "scenario2-crossing": ("pillar", "drone"),
    "open-space-discs": ("post", "drone", "satellite"),
    "scenario2-shelf": ("shelf",),
    "scenario3-table": ("table",),
    "scenario2-crate": ("crate",),
}


def obstacle_row(
    name: str, law: str, variant: str, mode: str, discs: tuple[str, ...]
) -> list[str]:
    """The cells of the obstacles page's row that the run report of `make laws` gives."""
    import json

    path = ROOT / "renders" / f"{name}-{variant}-{law}-{mode}.json"
    report = json.loads(path.read_text())
    stop, reach, V = report["stop"], report["time_to_reach"]["0.01"], report["V"]
    cells = [
        law,
        mode,
        variant,
        f"{report['final']['distance']:.3g}",
        "-" if reach is None else f"{reach:g}",
        "ok" if stop is None else f"{stop['kind']} `{stop['function']}` at {stop['t']:g} s",
    ]
    if mode == "dynamic":
        counts = report["contact_count_by_obstacle"]
        cells.append(", ".join(f"{n} ({k})" for k, n in counts.items()) or "0")
        by = report["min_clearance_by_obstacle"]
        rest = {k: v for k, v in by.items() if k not in discs}
        nearest = min(rest, key=rest.__getitem__)
        cells.append(", ".join(f"{k} {by[k]:.4f}" for k in (*discs, nearest)))
        cells.append(", ".join(f"{t:.0f}" for t in report["max_abs_torque"]))
    else:
        cells += ["", "", ""]
    cells.append("no" if V["monotone"] else f"{V['largest_increase']:.3g}")
    W = report["min_W"]
    smallest = {d: min(v for k, v in W.items() if k.startswith(f"{d}_link")) for d in discs}
    cells.append(", ".join(f"{d} {v:.3g}" for d, v in smallest.items()))
    return cells


def table_cells(line: str) -> list[str]:
    return [cell.strip() for cell in line.strip().strip("|").split("|")]


def test_the_obstacles_pages_tables_are_what_the_run_reports_say() -> None:
    """Each example's table on docs/obstacles.md holds one row per law, variant and mode,
    each what its committed run report (`make laws`) gives, in the order of the page."""
    lines = (ROOT / "docs" / "obstacles.md").read_text().splitlines()
    for name, discs in OBSTACLE_TABLES.items():
        start = next(
            i
            for i, line in enumerate(lines)
            if line.startswith(f"`models/examples/{name}.toml` (")
        )
        rows = [table_cells(line) for line in lines[start:] if line.startswith("| ")][2:14]
        expected = [
            obstacle_row(name, law, variant, mode, discs)
            for law in ("lyapunov", "cbf", "apf")
            for variant in ("paper", "clearance")
            for mode in ("kinematic", "dynamic")
        ]
        assert rows == expected, name
