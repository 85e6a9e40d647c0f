"""Argument types and shared arguments of the command line (`sim.cli` and its commands).

Each converter raises `argparse.ArgumentTypeError` with what was wrong and what is
allowed; `sim.cli` turns that into one line and exit code 2.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from sim.choices import VARIANTS
from sim.limits import MAX_WORKERS_PER_CORE
from sim.value_checks import require_folder

if TYPE_CHECKING:
    from sim.physics.stress import Stress
    from sim.scenario import Scenario
    from sim.stop import Stop


def positive_float(text: str) -> float:
    """A finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got '{text}'") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got '{text}'")
    return value


def at_least(smallest: int) -> Callable[[str], int]:
    """A converter to whole numbers >= `smallest`."""

    def whole(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = smallest - 1
        if value < smallest:
            raise argparse.ArgumentTypeError(
                f"expected a whole number >= {smallest}, got '{text}'"
            )
        return value

    return whole


def number_pair(allow_zero: bool = False) -> Callable[[str], tuple[float, float]]:
    """A converter of 'A' or 'A,B' to a pair of finite numbers > 0 (>= 0 if allowed)."""
    bound = ">= 0" if allow_zero else "> 0"

    def pair(text: str) -> tuple[float, float]:
        try:
            values = [float(v) for v in text.split(",")]
        except ValueError:
            values = []
        ok = len(values) in (1, 2) and all(
            math.isfinite(v) and (v >= 0 if allow_zero else v > 0) for v in values
        )
        if not ok:
            raise argparse.ArgumentTypeError(
                f"expected one or two finite numbers {bound} (A or A,B), got '{text}'"
            )
        return (values[0], values[-1])

    return pair


def positive_numbers(text: str) -> tuple[float, ...]:
    """'A' or 'A,B,...' as finite numbers > 0 (how many the arm takes is checked where
    the arm is known: `sim.physics.stress.Stress.for_joints`)."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if not all(math.isfinite(v) and v > 0 for v in values) or not values:
        raise argparse.ArgumentTypeError(
            f"expected finite numbers > 0 separated by commas (T or T1,T2,...), got '{text}'"
        )
    return values


def output_folder(text: str) -> Path:
    """An existing folder to write outputs into."""
    path = Path(text)
    require_folder(path, "output folder", argparse.ArgumentTypeError)
    return path


def add_scenario(p: argparse.ArgumentParser, optional: bool = False) -> None:
    """The SCENARIO positional and --avoidance, as every command takes them."""
    p.add_argument(
        "scenario",
        nargs="?" if optional else None,
        help="built-in name (scenario1, scenario2) or a .toml file",
    )
    p.add_argument(
        "--avoidance",
        choices=VARIANTS,
        help="avoidance variant (default: the scenario file's, 'paper' in the built-ins)",
    )


def law_name(text: str) -> str:
    """--law: a registered law's name, or FILE.py:ClassName (a user's law)."""
    from sim.laws import is_law_name, law_names

    if is_law_name(text):
        return text
    raise argparse.ArgumentTypeError(
        f"unknown law {text!r}; allowed: {', '.join(law_names())}, or FILE.py:ClassName"
    )


def add_law(p: argparse.ArgumentParser) -> None:
    """--law, for the commands that run a law (all but `bench` and `demo`)."""
    from sim.laws import law_entry, law_names

    laws = "; ".join(f"{n}: {law_entry(n).description}" for n in law_names())
    p.add_argument(
        "--law",
        type=law_name,
        metavar="NAME|FILE.py:CLASS",
        help=f"control law ({laws}; or a class of yours in a file); default: the scenario "
        "file's [law], lyapunov in the built-ins",
    )


def scenario_of(args: argparse.Namespace) -> Scenario:
    """The scenario that SCENARIO, --avoidance (`add_scenario`) and --law name."""
    from sim.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    if args.avoidance:
        scenario = scenario.with_variant(args.avoidance)
    law = getattr(args, "law", None)
    return scenario.with_law(law) if law else scenario


def check_outputs(
    outputs: Mapping[str, Path | None] | Iterable[Path],
    scenario: Scenario | None = None,
    report: Path | None = None,
) -> None:
    """Every output writable, and none another output or an input of the command.

    The inputs are every file the command reads: the scenario file, its arm MJCF and each
    file that includes, a law's file, and the report a run repeats. `outputs` maps a flag
    to its path, or is the paths of a study's outputs.
    """
    from sim.outputs.files import check_distinct, check_writable

    pairs = outputs.items() if isinstance(outputs, Mapping) else (("output", p) for p in outputs)
    named = list(pairs)
    inputs: list[tuple[str, Path | None]] = [("report", report)]
    if scenario is not None:
        model = scenario.model_files()
        inputs += [("scenario file", scenario.source), ("arm model", model.path)]
        inputs += [(f"file {p.name} the arm model includes", p) for p in model.paths[1:]]
        inputs += scenario.entry.inputs()
    check_distinct(named, inputs)
    for _, path in named:
        if path is not None:
            check_writable(path)


def add_stress(p: argparse.ArgumentParser) -> None:
    """The stress options of a dynamic run (`stress_of` reads them back)."""
    g = p.add_argument_group("physics under stress (dynamic mode)")
    g.add_argument(
        "--torque-limit",
        type=positive_numbers,
        metavar="T[,T2,...]",
        help="motor saturation [N m]: one for every joint, or one per joint",
    )
    g.add_argument(
        "--mass-scale",
        type=positive_float,
        default=1.0,
        help="mass factor of the controller's model of the arm (model mismatch)",
    )
    g.add_argument(
        "--noise",
        type=number_pair(allow_zero=True),
        default=(0.0, 0.0),
        metavar="SQ[,SW]",
        help="measurement noise std on q [rad] and omega [rad/s]",
    )
    g.add_argument("--seed", type=at_least(0), default=0, help="seed of the noise")
    g.add_argument(
        "--control-every",
        type=at_least(1),
        default=1,
        metavar="K",
        help="update the controller every K physics steps, holding its torques",
    )


def stress_of(args: argparse.Namespace) -> Stress | None:
    """The `Stress` that `add_stress`'s options name; None for the ideal loop."""
    from sim.physics.stress import Stress

    stress = Stress(
        torque_limit=args.torque_limit,
        mass_scale=args.mass_scale,
        noise=args.noise,
        seed=args.seed,
        control_every=args.control_every,
    )
    return None if stress == Stress() else stress


def check_workers(workers: int | None, scheduler: str | None, runs: int) -> None:
    """--workers, when given: at most `MAX_WORKERS_PER_CORE` times the machine's cores
    and no more than the command's runs (a process with nothing to do only costs its
    start), and not with a scheduler's address, whose own workers run everything.

    Raises:
        OptionError: Any of these.
    """
    from sim.errors import OptionError
    from sim.studies.parallel import LOCAL

    if workers is None:
        return
    if scheduler not in (None, LOCAL):
        raise OptionError(
            f"--workers {workers}: the scheduler at {scheduler} runs the work on its own "
            "workers; give --workers with --scheduler local or without --scheduler"
        )
    cores = os.cpu_count() or 1
    cap, why = min(
        (MAX_WORKERS_PER_CORE * cores, f"{MAX_WORKERS_PER_CORE} x the {cores} cores"),
        (runs, f"the {runs} runs of this command"),
    )
    if workers > cap:
        raise OptionError(f"--workers {workers} is more than {why}; allowed: at most {cap}")


@contextmanager
def progress_bar(total: int, label: str) -> Iterator[Callable[[int], object]]:
    """A tqdm progress bar on stderr (off when stderr is not a terminal)."""
    from tqdm import tqdm

    bar = tqdm(total=total, desc=label, unit="run", disable=None, file=sys.stderr, leave=False)
    try:
        yield bar.update
    finally:
        bar.close()


def stop_exit(stop: Stop | None) -> int:
    """A command's exit code from how its run ended: 0, or 1 after the line
    `  STOPPED: ...` when the run stopped early."""
    if stop is None:
        return 0
    print(f"  STOPPED: {stop.message}")
    return 1
