"""`python -m sim` and the `lyapunov-arm` console script: see `sim.cli`."""

import os
import sys
from typing import NoReturn


def entry() -> NoReturn:
    """Run the command line and exit with its code.

    A Ctrl-C that lands outside the command's own handling (during the imports, which
    under load take a second or more) is still `interrupted` and 130, not a death by
    SIGINT (-2).
    """
    try:
        _run()
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        sys.exit(130)


def _run() -> NoReturn:
    try:
        from sim.cli import main
    except (ImportError, AttributeError, OSError) as err:  # MuJoCo's MUJOCO_GL backend failed
        backend = os.environ.get("MUJOCO_GL")
        print(
            f"error: MuJoCo cannot load MUJOCO_GL={backend} ({type(err).__name__}: {err}); "
            "unset MUJOCO_GL to use EGL",
            file=sys.stderr,
        )
        sys.exit(2)
    sys.exit(main())


if __name__ == "__main__":
    entry()
