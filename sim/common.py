"""What every part of `sim` shares: array types, the allowed values of modes and
settings, defaults with their units, the project's folders, and the checks of numbers.

One home for each, so that a default or an allowed value is stated once: the command
line takes its `choices` from the `Literal` types here (`typing.get_args`).
"""

from __future__ import annotations

import difflib
import math
import os
import stat
import sys
from collections.abc import Callable, Collection
from pathlib import Path
from typing import Literal, TypeVar, get_args

import numpy as np
from numpy.typing import NDArray

from controller.types import Array
from sim.errors import OptionError, ScenarioError, SimError
from sim.json_document import Document

__all__ = ["Array", "BoolArray"]  # Array is the controller's: one alias everywhere

BoolArray = NDArray[np.bool_]
T = TypeVar("T")

Mode = Literal["kinematic", "dynamic"]
Integrator = Literal["euler", "implicitfast", "rk4"]
Variant = Literal["paper", "clearance"]
MODES: tuple[Mode, ...] = get_args(Mode)
INTEGRATORS: tuple[Integrator, ...] = get_args(Integrator)
VARIANTS: tuple[Variant, ...] = get_args(Variant)

ROOT = Path(__file__).resolve().parent.parent
MODELS_DIR = ROOT / "models"
RENDERS = ROOT / "renders"

OUTPUT_STEP = 0.01  # [s]: trajectories are sampled this often


# Caps: the most one command may ask for. Beyond them a request is refused before any
# work, in one line that gives the estimate; `docs/cli.md` lists them.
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


def is_number(value: object) -> bool:
    """True for a finite int or float (bool excluded: TOML's `true` is no number).

    An int too large for a float (TOML allows 400 digits) is no finite number either.
    """
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def is_positive(value: object) -> bool:
    """True for a finite number > 0."""
    return is_number(value) and value > 0  # type: ignore[operator]


def is_whole(value: object, smallest: int) -> bool:
    """True for an int (bool excluded) >= `smallest`."""
    return isinstance(value, int) and not isinstance(value, bool) and value >= smallest


def require_positive(name: str, value: object, error: type[Exception] = SimError) -> float:
    """`value` as a float, or `error` saying in one line that it must be a number > 0."""
    if not is_positive(value):
        raise error(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)  # type: ignore[arg-type]


def require_at_most(what: str, count: float, cap: float, unit: str) -> None:
    """OptionError, with the estimate, when a request's size `count` exceeds `cap`."""
    if not count <= cap:
        shown = f"{count:.3g}"
        if float(shown) <= cap:  # rounded, it would look allowed: show it as given
            shown = repr(count)
        raise OptionError(f"{what}: {shown} {unit}; allowed: at most {cap:.3g}")


def read_regular(
    path: Path, label: str, cap: int = MAX_INPUT_FILE, error: type[Exception] = SimError
) -> bytes:
    """The bytes of the regular file `path`, at most `cap` of them, or `error` in one line.

    Opened without blocking, so that a FIFO or a device is refused rather than read
    forever; `label` names the file in the message ("scenario file x.toml").
    """
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except FileNotFoundError:
        raise error(f"{label} not found") from None
    except OSError as err:
        raise error(f"{label} cannot be read: {err.strerror}") from None
    # Checked on the descriptor, before `fdopen`, which refuses a folder with its own error.
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        what = "a folder" if stat.S_ISDIR(mode) else "not a regular file"
        raise error(f"{label} is {what}; allowed: a regular file")
    with os.fdopen(fd, "rb") as handle:
        try:
            data = handle.read(cap + 1)
        except OSError as err:
            raise error(f"{label} cannot be read: {err.strerror}") from None
    if len(data) > cap:
        raise error(f"{label} is larger than {cap} bytes; allowed: at most {cap}")
    return data


def require_folder(folder: Path, label: str, error: type[Exception] = SimError) -> None:
    """Nothing when `folder` is an existing folder; else `error` in one line that tells a
    missing folder from something else in its place (a file)."""
    if not folder.is_dir():
        what = "is not a folder" if folder.exists() else "does not exist"
        raise error(f"{label} {quote(str(folder))} {what}; allowed: an existing folder")


def read_text(path: Path, label: str, error: type[Exception] = SimError) -> str:
    """`read_regular`, decoded as UTF-8."""
    try:
        return read_regular(path, label, error=error).decode()
    except UnicodeDecodeError as err:
        raise error(f"{label} cannot be read: {err}") from None


def parse_document(
    parse: Callable[[str], T], text: str, label: str, kind: str, error: type[Exception]
) -> T:
    """`parse(text)` (`json.loads`, `tomllib.loads`), or `error` in one line naming `label`.

    Both decoders raise a subclass of ValueError for bad syntax, and ValueError itself for
    an integer of more digits than Python converts, whose own message tells a programmer
    how to raise the limit: a user is told the limit instead.
    """
    try:
        return parse(text)
    except RecursionError:
        raise error(f"{label} is nested too deeply to be read") from None
    except ValueError as err:
        if type(err) is ValueError:
            limit = sys.get_int_max_str_digits()
            raise error(
                f"{label}: an integer of more than {limit} digits; allowed: at most {limit}"
            ) from None
        raise error(f"{label} is not valid {kind}: {err}") from None


def check_keys(
    table: Document,
    schema: Collection[str],
    where: str,
    src: str,
    error: type[Exception] = ScenarioError,
) -> None:
    """Every key of `table` is one of `schema`'s; else the closest one is suggested."""
    for key in table:
        if key not in schema:
            close = difflib.get_close_matches(key, list(schema), n=1)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            allowed = ", ".join(schema)
            raise error(f"{src}: unknown key {quote(where + key)}{hint} (allowed: {allowed})")


def quote(text: str) -> str:
    """'text' in quotes, or its repr when it holds a newline or another control character,
    so that a message that shows it stays on one line."""
    return f"'{text}'" if text.isprintable() else repr(text)


def require_whole(
    name: str, value: object, smallest: int, error: type[Exception] = SimError
) -> int:
    """`value` as an int, or `error` saying in one line that it must be whole, >= smallest."""
    if not is_whole(value, smallest):
        raise error(f"{name} must be a whole number >= {smallest}, got {value!r}")
    return int(value)  # type: ignore[call-overload]


# The environment variable that runs the physics loop interpreted, each law's kernel as
# the Python code it is written in (NumPy checks every index; a debugger stops in it):
# how a kernel is debugged (`docs/write-your-own-law.md`).
KERNELS = "LYAPUNOV_ARM_KERNELS"


def kernels_in_python() -> bool:
    """Whether `KERNELS` says python; one line if it says neither that nor compiled."""
    value = os.environ.get(KERNELS, "compiled")
    if value not in ("compiled", "python"):
        raise OptionError(f"{KERNELS}={value!r}; allowed: compiled, python")
    return value == "python"
