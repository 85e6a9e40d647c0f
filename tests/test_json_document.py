"""The one writer of results to JSON, and the schema version every report carries."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from hashlib import sha256
from pathlib import Path

import numpy as np
import pytest

from helpers import assert_refused
from sim.json_document import (
    INLINE,
    OMIT_EMPTY,
    OMIT_NONE,
    SCHEMA_VERSION,
    SKIP,
    TIME,
    json_object,
    json_value,
    named,
)
from sim.outputs.files import write_json

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Inner:
    a: int
    b: float = field(metadata=TIME)


@dataclass(frozen=True)
class Outer:
    first: str
    inner: Inner = field(metadata=INLINE)
    renamed: tuple[float, ...] = field(metadata=named("solver"))
    gone: int | None = field(default=None, metadata=OMIT_NONE)
    empty: dict[str, int] = field(default_factory=dict, metadata=OMIT_EMPTY)
    kept: None = None
    held: object = field(default=None, metadata=SKIP)
    last: np.ndarray = field(default_factory=lambda: np.array([1.5, 2.0]))
    entries: dict[str, int] = field(default_factory=lambda: {"k1": 1}, metadata=INLINE)


def test_a_dataclass_is_written_field_by_field_in_order_as_its_metadata_says() -> None:
    value = Outer("x", Inner(1, 0.1 + 0.2), (1.0, 2.0), held=object())
    assert list(json_object(value).items()) == [
        ("first", "x"),
        ("a", 1),
        ("b", 0.3),  # 0.30000000000000004 to 1 ns
        ("solver", [1.0, 2.0]),
        ("kept", None),
        ("last", [1.5, 2.0]),
        ("k1", 1),
    ]
    assert json_object(Outer("x", Inner(1, 2), (), gone=0, empty={"k": 1}))["gone"] == 0


@pytest.mark.parametrize(
    "value", [{1: 2}, {"s": {3}}, Path("x"), object()], ids=["int key", "set", "path", "object"]
)
def test_a_value_json_has_no_form_for_is_refused_not_written_as_text(value: object) -> None:
    with pytest.raises(TypeError):
        json_value(value)


def test_a_field_written_in_place_must_hold_an_object() -> None:
    @dataclass(frozen=True)
    class Listed:
        values: list[int] = field(metadata=INLINE)

    with pytest.raises(TypeError, match="written in place"):
        json_object(Listed([1, 2]))


def test_every_report_file_starts_with_its_schema_version(tmp_path: Path) -> None:
    path = tmp_path / "r.json"
    write_json(path, Inner(1, float("inf")))
    assert json.loads(path.read_text()) == {
        "schema_version": SCHEMA_VERSION,
        "a": 1,
        "b": None,
        "b_non_finite": "inf",
    }


def _committed_reports() -> list[Path]:
    """The reports in renders/, less the benchmarks' figures (`make bench` rewrites those,
    timings that differ run to run, with the pages that quote them) and the replays'
    scene documents, which no command reads back (the browser page does, by their own
    `version`: `sim.outputs.web.replay`)."""
    found = sorted((ROOT / "renders").glob("*.json"))
    left_out = ("bench", "-bench-", "-replay.json")
    return [p for p in found if not any(part in p.name for part in left_out)]


def test_every_committed_report_carries_the_schema_version_of_this_code() -> None:
    reports = _committed_reports()
    assert len(reports) > 50
    for path in reports:
        assert next(iter(json.loads(path.read_text()))) == "schema_version", path.name
        assert json.loads(path.read_text())["schema_version"] == SCHEMA_VERSION, path.name


@pytest.mark.parametrize("schema", [SCHEMA_VERSION + 1, 0, "2", True, None])
def test_a_report_of_a_schema_this_version_does_not_read_is_refused_in_one_line(
    schema: object, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    report = json.loads((ROOT / "renders/scenario1-paper-lyapunov-kinematic.json").read_text())
    path = tmp_path / "later.json"
    path.write_text(json.dumps(report | {"schema_version": schema}))
    argv = ["run", "--from-report", str(path), "--json", str(tmp_path / "out.json")]
    assert_refused(argv, tmp_path, capsys, 2, "schema_version")


def test_the_committed_reports_differ_from_before_the_schema_version_by_that_key_alone() -> None:
    """Each report of renders/ that the code before the key wrote is, but for its
    `schema_version` line, that file (tests/reports_before_schema.json: their SHA-256,
    and why); reports of examples added since are not in it.

    The record of one change: a later change that moves a report's numbers regenerates
    it, and its digest here with it."""
    before = json.loads((ROOT / "tests/reports_before_schema.json").read_text())["sha256"]
    assert set(before) <= {p.name for p in _committed_reports()}
    for name, digest in before.items():
        first, line, rest = (ROOT / "renders" / name).read_text().split("\n", 2)
        assert line == f'  "schema_version": {SCHEMA_VERSION},', name
        assert sha256(f"{first}\n{rest}".encode()).hexdigest() == digest, name
