"""`python -m sim` and the `lyapunov-arm` console script: see `sim.cli`."""

import atexit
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
    from sim.cli import main  # which imports MuJoCo with the command's module

    sys.exit(main())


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
