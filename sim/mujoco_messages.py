"""MuJoCo's messages as the project shows them: its warnings kept off the terminal while
the loop reads them itself, its multi-line errors as one line."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import mujoco


@contextlib.contextmanager
def quiet_warnings() -> Iterator[None]:
    """MuJoCo's warning handler silenced inside the block, restored after it.

    MuJoCo's own handler prints to stderr and writes MUJOCO_LOG.TXT into the working
    folder. The dynamic loop reads the same warnings from MjData.warning and reports them
    in one line, so while it runs the handler is a no-op; outside, a user's program
    keeps whatever handler it had.
    """
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda _message: None)
    try:
        yield
    finally:
        mujoco.set_mju_user_warning(previous)


def one_line(err: BaseException) -> str:
    """MuJoCo's multi-line messages (error, then the element) as one line."""
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    return "; ".join(lines) or type(err).__name__
