"""The signals that end a command, as the parallel work handles them
(`sim.studies.parallel`): a worker leaves them to its parent and dies with it, and a
block of the parent's can hold them until it is done."""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import threading
from collections.abc import Iterator

SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)  # those that end a command


def leave_signals_to_the_parent(parent: int | None) -> None:
    """A worker ignores Ctrl-C, SIGTERM and SIGHUP sent to its process group: the parent
    takes them, and ends the workers itself (`sim.studies.parallel`). On Linux the kernel
    also kills it when the parent is gone, so that no race between a signal and the
    pool's own bookkeeping can leave a worker behind (one that ignores those signals,
    waiting on a queue no one writes to, and holding the command's stderr open)."""
    for each in SIGNALS:
        signal.signal(each, signal.SIG_IGN)
    die_with(parent)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, SIGNALS)


PR_SET_PDEATHSIG = 1  # prctl(2): the signal a process gets when its parent ends


def die_with(parent: int | None) -> None:
    """SIGKILL when the parent ends (Linux's prctl); elsewhere only the parent ends them.
    `parent`, when known, is checked after: it may have ended before the request."""
    if not sys.platform.startswith("linux"):
        return
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if parent is not None and os.getppid() != parent:
        os._exit(1)


@contextlib.contextmanager
def signals_blocked() -> Iterator[None]:
    """The signals that end a command blocked in this thread inside the block (the
    processes it starts inherit the mask)."""
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


@contextlib.contextmanager
def signals_held() -> Iterator[None]:
    """Ctrl-C, SIGTERM and SIGHUP that arrive in the block take effect when it is done,
    as if they arrived then: a LocalCluster interrupted while it starts is not yet the
    command's to close, and Dask's exit handler fails on its half-started workers (a
    traceback). Blocked in this thread meanwhile, they never reach the threads the block
    starts (the cluster's event loop), nor the processes those start (its workers,
    which the command closes itself)."""
    held: list[int] = []

    def hold(signum: int, _frame: object) -> None:
        held.append(signum)

    previous = (
        {each: signal.signal(each, hold) for each in SIGNALS}
        if threading.current_thread() is threading.main_thread()  # where Python takes them
        else {}
    )
    try:
        with signals_blocked():
            yield
    finally:
        for each, handler in previous.items():
            signal.signal(each, handler)
        if held:
            signal.raise_signal(held[0])
