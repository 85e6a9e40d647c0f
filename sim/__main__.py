"""`python -m sim` and the `lyapunov-arm` console script: see `sim.cli`."""

import os
import sys
from typing import NoReturn

from sim.signals import end_on_signals, interrupted


def entry() -> NoReturn:
    """Run the command line and exit with its code.

    The signals that end a command end it from the start, so a Ctrl-C or SIGTERM during
    the imports (which under load take a second or more) is `interrupted` and 128 + the
    signal too, not a death by the signal.
    """
    end_on_signals()
    try:
        _run()
    except KeyboardInterrupt as err:
        sys.exit(interrupted(err))


def _run() -> NoReturn:
    try:
        from sim.cli import main
    except (ImportError, AttributeError, OSError) as err:  # MuJoCo's MUJOCO_GL backend failed
        _raise_the_interrupt_behind(err)
        backend = os.environ.get("MUJOCO_GL")
        print(
            f"error: MuJoCo cannot load MUJOCO_GL={backend} ({type(err).__name__}: {err}); "
            "unset MUJOCO_GL to use EGL",
            file=sys.stderr,
        )
        sys.exit(2)
    sys.exit(main())


def _raise_the_interrupt_behind(err: BaseException) -> None:
    """The signal itself, if one caused `err`: a C extension interrupted while it starts
    (MuJoCo's, built with pybind11) fails to import with "initialization failed"."""
    cause: BaseException | None = err
    while cause is not None:
        if isinstance(cause, KeyboardInterrupt):
            raise cause from None
        cause = cause.__cause__ or cause.__context__


if __name__ == "__main__":
    entry()
