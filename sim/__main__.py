"""`python -m sim`: see `sim.cli`."""

import os
import sys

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
