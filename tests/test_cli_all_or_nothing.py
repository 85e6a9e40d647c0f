"""A command with several outputs writes all of them or none, whether
a write fails (a full disk) or a rename into place does (after another succeeded)."""

from __future__ import annotations

import errno
import os
from collections.abc import Callable
from pathlib import Path

import pytest

from helpers import RUN, folder_snapshot, scenario
from sim.cli import main


def _full_disk(monkeypatch: pytest.MonkeyPatch, suffix: str) -> None:
    """Writing any file ending in `suffix` fails as on a full disk."""
    import sim.outputs.figure
    import sim.outputs.files

    original = sim.outputs.files.write_atomic

    def write_atomic(path: Path, write: Callable[..., object]) -> None:
        def fill(handle: object) -> None:
            if path.suffix == suffix:
                raise OSError(errno.ENOSPC, "No space left on device")
            write(handle)

        original(path, fill)

    monkeypatch.setattr(sim.outputs.files, "write_atomic", write_atomic)
    monkeypatch.setattr(sim.outputs.figure, "write_atomic", write_atomic)


ALL_OR_NOTHING = {
    "run: the CSV after the JSON": (
        [*RUN, "--json", "{dir}/r.json", "--trajectory", "{dir}/r.csv"],
        ".csv",
    ),
    "run: the JSON, the CSV fine": (
        [*RUN, "--json", "{dir}/r.json", "--trajectory", "{dir}/r.csv"],
        ".json",
    ),
    "a map: the figure after the JSON": (
        ["sweep", "{dir}/s.toml", "--only", "roa", "--grid", "2", "--out", "{dir}"],
        ".png",
    ),
    "a stress ladder: the figure after the JSON": (
        [
            "stress",
            "{dir}/s.toml",
            "--axis",
            "noise",
            "--values",
            "0.1",
            "--t-final",
            "0.05",
            "--workers",
            "1",
            "--out",
            "{dir}",
            "--quiet",
        ],
        ".png",
    ),
}


@pytest.mark.parametrize("case", list(ALL_OR_NOTHING))
def test_a_command_that_fails_on_one_output_writes_none(
    case: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Class 2: exit 2 means nothing written, not the outputs before the one that failed."""
    argv, suffix = ALL_OR_NOTHING[case]
    scenario()(tmp_path)
    before = folder_snapshot(tmp_path)
    _full_disk(monkeypatch, suffix)
    capsys.readouterr()
    code = main([a.replace("{dir}", str(tmp_path)) for a in argv])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and "No space left on device" in err, err
    assert folder_snapshot(tmp_path) == before


# case -> (the outputs there before, the output whose rename into place fails)
RENAMES = {
    "the second rename, both outputs there before": (("r.json", "r.csv"), "r.csv"),
    "the second rename, the first output new": (("r.csv",), "r.csv"),
    "the first rename": (("r.json", "r.csv"), "r.json"),
}


@pytest.mark.parametrize("case", list(RENAMES))
def test_a_rename_that_fails_puts_back_every_output_renamed_before_it(
    case: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Class 2, the renames: all or nothing holds after the first output is in place."""
    there, failing = RENAMES[case]
    scenario()(tmp_path)
    for name in there:
        (tmp_path / name).write_text(f"the previous {name}")
    before = folder_snapshot(tmp_path)
    replace = os.replace

    def refuse(source: str | Path, target: str | Path) -> None:
        if Path(target).name == failing and Path(source).name.startswith(f".{failing}."):
            raise OSError(errno.EIO, "Input/output error")
        replace(source, target)

    monkeypatch.setattr(os, "replace", refuse)
    capsys.readouterr()
    code = main(
        [a.replace("{dir}", str(tmp_path)) for a in RUN]
        + ["--json", str(tmp_path / "r.json"), "--trajectory", str(tmp_path / "r.csv")]
    )
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and "Input/output error" in err, err
    assert folder_snapshot(tmp_path) == before
