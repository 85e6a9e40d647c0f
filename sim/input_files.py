"""Reading a file the user gives: a regular file of bounded size (never a FIFO read
forever), decoded, and parsed as TOML or JSON, each failure one line naming the file."""

from __future__ import annotations

import os
import stat
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

from sim.errors import SimError
from sim.limits import MAX_INPUT_FILE

T = TypeVar("T")


def read_regular(
    path: Path, label: str, cap: int = MAX_INPUT_FILE, error: type[Exception] = SimError
) -> bytes:
    """The bytes of the regular file `path`, at most `cap` of them, or `error` in one line.

    Opened without blocking, so that a FIFO or a device is refused rather than read
    forever; `label` names the file in the message ("scenario file x.toml").
    """
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except FileNotFoundError:
        raise error(f"{label} not found") from None
    except OSError as err:
        raise error(f"{label} cannot be read: {err.strerror}") from None
    # Checked on the descriptor, before `fdopen`, which refuses a folder with its own error.
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        what = "a folder" if stat.S_ISDIR(mode) else "not a regular file"
        raise error(f"{label} is {what}; allowed: a regular file")
    with os.fdopen(fd, "rb") as handle:
        try:
            data = handle.read(cap + 1)
        except OSError as err:
            raise error(f"{label} cannot be read: {err.strerror}") from None
    if len(data) > cap:
        raise error(f"{label} is larger than {cap} bytes; allowed: at most {cap}")
    return data


def read_text(path: Path, label: str, error: type[Exception] = SimError) -> str:
    """`read_regular`, decoded as UTF-8."""
    try:
        return read_regular(path, label, error=error).decode()
    except UnicodeDecodeError as err:
        raise error(f"{label} cannot be read: {err}") from None


def parse_document(
    parse: Callable[[str], T], text: str, label: str, kind: str, error: type[Exception]
) -> T:
    """`parse(text)` (`json.loads`, `tomllib.loads`), or `error` in one line naming `label`.

    Both decoders raise a subclass of ValueError for bad syntax, and ValueError itself for
    an integer of more digits than Python converts, whose own message tells a programmer
    how to raise the limit: a user is told the limit instead.
    """
    try:
        return parse(text)
    except RecursionError:
        raise error(f"{label} is nested too deeply to be read") from None
    except ValueError as err:
        if type(err) is ValueError:
            limit = sys.get_int_max_str_digits()
            raise error(
                f"{label}: an integer of more than {limit} digits; allowed: at most {limit}"
            ) from None
        raise error(f"{label} is not valid {kind}: {err}") from None
