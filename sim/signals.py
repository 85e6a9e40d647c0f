"""The signals that end a command: SIGINT (Ctrl-C), SIGTERM and SIGHUP, as one exception.

Light on purpose (the standard library only): `python -m sim` takes the signals this way
before it imports the command line, which under load takes a second or more.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator
from typing import Any


class Interrupted(KeyboardInterrupt):
    """A signal that ends a command as Ctrl-C does (SIGINT, SIGTERM, SIGHUP).

    A subclass, never KeyboardInterrupt itself: CPython marks a KeyboardInterrupt that
    leaves code run by `exec` or `eval` of a string (a dataclass's generated methods, a
    namedtuple) as unhandled, and `python -m` then ends by SIGINT (-2) after its own exit
    code, even when the interrupt was handled.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


ENDING = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def _interrupt(signum: int, _frame: object) -> None:
    # The first signal unwinds the command, whose clean-up (temporary files removed,
    # worker processes killed) must not be cut short by a second: that one is ignored.
    for each in ENDING:
        signal.signal(each, signal.SIG_IGN)
    raise Interrupted(signum)


def end_on_signals() -> dict[int, Any]:
    """From now on SIGINT, SIGTERM and SIGHUP raise `Interrupted`, except a signal
    ignored already (`nohup`), which stays ignored. Only in the main thread, where Python
    takes signals.

    Returns:
        The handlers replaced, by signal.
    """
    if threading.current_thread() is not threading.main_thread():
        return {}
    return {
        each: signal.signal(each, _interrupt)
        for each in ENDING
        if signal.getsignal(each) is not signal.SIG_IGN
    }


@contextlib.contextmanager
def signals_end_the_command() -> Iterator[None]:
    """SIGTERM (kill, timeout, a batch system) and SIGHUP (a closed terminal) end a
    command as Ctrl-C does: clean-up runs, exit code 128 + the signal (`end_on_signals`);
    the previous handlers are restored after, unless a signal ends the process."""
    previous = end_on_signals()
    interrupted = False
    try:
        yield
    except Interrupted:
        interrupted = True
        raise
    finally:
        for each, handler in previous.items():
            if not interrupted:
                signal.signal(each, handler)


def raise_the_interrupt_behind(err: BaseException) -> None:
    """The signal itself, if one caused `err`: a C extension interrupted while it starts
    (MuJoCo's, built with pybind11) fails to import with "initialization failed"."""
    cause: BaseException | None = err
    while cause is not None:
        if isinstance(cause, KeyboardInterrupt):
            raise cause from None
        cause = cause.__cause__ or cause.__context__


def interrupted(err: KeyboardInterrupt) -> int:
    """`interrupted` on stderr; the exit code, 128 + the signal (Ctrl-C's if none)."""
    print("interrupted", file=sys.stderr)
    return 128 + getattr(err, "signum", signal.SIGINT)
