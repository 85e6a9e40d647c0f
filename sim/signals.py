"""The signals that end a command: SIGINT (Ctrl-C), SIGTERM and SIGHUP, as one exception.

Light on purpose (the standard library only): `python -m sim` takes the signals this way
before it imports the command line, which under load takes a second or more.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from types import FrameType
from typing import Any, TypeAlias

# What `signal.signal` returns and takes: a function, SIG_DFL, SIG_IGN or None.
Handler: TypeAlias = Callable[[int, FrameType | None], Any] | int | signal.Handlers | None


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


def _interrupt_dropping(signum: int, _frame: object) -> None:
    # As `_interrupt`, but a second signal already pending when this handler runs (a
    # worker reached by the group's Ctrl-C and its parent's SIGTERM at once) finds a
    # handler, not SIG_IGN, for which Python would print a "race condition" error.
    for each in ENDING:
        signal.signal(each, _drop)
    raise Interrupted(signum)


def _drop(_signum: int, _frame: object) -> None:
    """A signal during the clean-up of the first: nothing."""


def end_on_signals(exits_by_os_exit: bool = False) -> dict[int, Handler]:
    """From now on SIGINT, SIGTERM and SIGHUP raise `Interrupted`, except a signal
    ignored already (`nohup`), which stays ignored. Only in the main thread, where Python
    takes signals.

    Args:
        exits_by_os_exit: The process ends by `os._exit`, never by the interpreter's own
            exit: the signals after the first are dropped by a handler instead of
            ignored. (The interpreter's exit puts the default handlers back, by which a
            late signal would kill a process that gave them one.)

    Returns:
        The handlers replaced, by signal.
    """
    if threading.current_thread() is not threading.main_thread():
        return {}
    handler = _interrupt_dropping if exits_by_os_exit else _interrupt
    return {
        each: signal.signal(each, handler)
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
