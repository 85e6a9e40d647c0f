"""The caps on what one command may ask for, with their units, and the default output
step: each stated once. Beyond a cap a request is refused before any work, in one line
that gives the estimate (`sim.value_checks.require_at_most`); `docs/cli.md` lists them."""

from __future__ import annotations

OUTPUT_STEP = 0.01  # [s]: trajectories are sampled this often

MAX_T_FINAL = 1e4  # [s] of simulated time in one run
MAX_STEPS = 10**8  # physics steps in one dynamic run (about 15 minutes compiled)
MAX_SAMPLES = 10**7  # output samples in one run (held in memory)
MAX_NOISE_UPDATES = 10**7  # noisy control updates in one run (their noise: 320 MB)
MAX_RUNS = 10**6  # runs in one parameter sweep
MAX_FRAMES = 10**6  # frames in one video (9 hours at 30 fps)
MAX_GRID = 1000  # cells per axis of a region-of-attraction map
MIN_RTOL = 1e-12  # the tightest relative tolerance the integrators are asked to meet
MAX_GAIN = 1e6  # alpha [1/s] and beta: far beyond every scenario, short of overflow
MAX_RATE = 3600.0  # [deg/s] initial joint rate
MAX_NAME = 100  # characters of a scenario name, which names output files
MAX_VIEW_WALL = 86400.0  # [s] of wall-clock time one `view` may take, t_final / speed
# Worker processes a command may start per core: beyond a few, each only adds its memory
# and start-up time (`--workers`).
MAX_WORKERS_PER_CORE = 4
MAX_INPUT_FILE = 10**7  # [bytes] of a scenario file, a report, an MJCF or one of its includes
