"""Parts run in processes that clean up after themselves (`map_cleaning_up`): results in
order, and a part that fails ends the others, whose temporary files go with them."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from sim.errors import InitialContact, ScenarioError, SimError
from sim.outputs.files import atomic_path
from sim.studies.parallel import map_cleaning_up


def _square(x: int) -> int:
    return x * x


def _write_or_fail(job: tuple[str, Path]) -> str:
    what, folder = job
    if what == "fail":
        time.sleep(0.5)  # the other part is under way, its temporary file open
        raise ScenarioError("this part is refused")
    with atomic_path(folder / "slow.txt") as tmp:
        tmp.write_text("half")
        time.sleep(60)  # ended long before by the other part's failure
    return what


def _refuse_with_fields(x: int) -> int:
    # Its constructor takes more than the message: as pickled, it cannot be rebuilt.
    raise InitialContact(f"part {x} starts in contact", "link1", "wall", 0.01)


def test_the_results_come_in_the_order_of_the_items_whatever_ran_them():
    assert map_cleaning_up(_square, [3, 1, 2, 5], workers=2) == [9, 1, 4, 25]


def test_a_part_that_fails_ends_the_others_and_their_temporary_files_go(tmp_path: Path):
    with pytest.raises(ScenarioError, match="this part is refused"):
        map_cleaning_up(_write_or_fail, [("write", tmp_path), ("fail", tmp_path)], workers=2)
    # Waited for instead of ended, the writer would have put slow.txt in place.
    assert list(tmp_path.iterdir()) == []


def test_an_error_that_cannot_be_rebuilt_arrives_as_its_kind_with_its_line():
    with pytest.raises(SimError, match="part 1 starts in contact") as refused:
        map_cleaning_up(_refuse_with_fields, [1, 1], workers=2)  # whichever ends first
    assert type(refused.value) is SimError  # still exit 2 on the command line
