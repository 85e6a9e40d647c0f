"""`python -m sim` and the `lyapunov-arm` console script: see `sim.cli`."""

import atexit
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
    atexit.register(_wait_for_the_resource_tracker)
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


def _wait_for_the_resource_tracker() -> None:
    """multiprocessing's resource tracker (a Dask LocalCluster's workers share it) ended
    and waited for, so that it does not outlive the command: by itself it ends only once
    it reads the end of its pipe, a moment after this process has gone. Registered
    before anything imports multiprocessing, this runs after multiprocessing's own exit
    handler (atexit runs the last registered first), whose finalizers tell the tracker
    about the semaphores they remove."""
    tracker = sys.modules.get("multiprocessing.resource_tracker")
    if tracker is not None:
        tracker._resource_tracker._stop()


if __name__ == "__main__":
    entry()
