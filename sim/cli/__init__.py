"""The command line: a registry of commands, each a module of this package.

Each command module offers `add_parser(subparsers)` and `main(args) -> int` (as
dm_control's suite registers its domains); this module only loops over them, parses and
turns errors into exit codes. A command line that names its command imports that
command's module alone (the others' imports would cost every run a fifth of a second);
`--help` before any command, or a name that is none, imports them all to list them.

Bad input gets one line on stderr naming what is wrong and what is allowed, exit code 2,
and nothing written; a run that stops early (a barrier crossed, a solver failure) exits
1 after writing its report. `--debug` shows the traceback of an unexpected error.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings
from collections.abc import Callable, Sequence
from types import ModuleType
from typing import NoReturn

from controller import ParameterError
from sim.errors import RunFailed, SimError
from sim.signals import interrupted, raise_the_interrupt_behind, signals_end_the_command

# Each command's module, in the order `--help` lists them.
COMMANDS = {
    "run": "sim.cli.run",
    "figure": "sim.cli.figure",
    "compare": "sim.cli.compare",
    "compare-laws": "sim.cli.compare_laws",
    "stress": "sim.cli.stress",
    "demo": "sim.cli.demo",
    "render": "sim.cli.render",
    "view": "sim.cli.view",
    "sweep": "sim.cli.sweep",
}


def command_module(name: str) -> ModuleType:
    """The module of the command `name`, imported on first use (and MuJoCo with it).

    Raises:
        SimError: It failed to import, as when MuJoCo cannot load the rendering backend
            MUJOCO_GL names; a signal that interrupted the import is raised instead.
    """
    try:
        return importlib.import_module(COMMANDS[name])
    except (ImportError, AttributeError, OSError, RuntimeError) as err:
        raise_the_interrupt_behind(err)
        backend = os.environ.get("MUJOCO_GL")
        failed = f"{type(err).__name__}: {err}"
        if backend is None:
            raise SimError(f"the {name} command failed to import ({failed})") from None
        raise SimError(
            f"MuJoCo cannot load MUJOCO_GL={backend} ({failed}); unset MUJOCO_GL to use EGL"
        ) from None


class Parser(argparse.ArgumentParser):
    """argparse, but a usage error is a `SimError` (one line, exit code 2)."""

    def error(self, message: str) -> NoReturn:
        raise SimError(f"{self.prog}: {message}")


def build_parser(prog: str = "python -m sim", only: str | None = None) -> argparse.ArgumentParser:
    """The parser of `python -m sim` (or `lyapunov-arm`) with every registered command,
    or with the command `only` alone."""
    parser = Parser(prog=prog, description="Lyapunov arm control on MuJoCo physics")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for name in [only] if only in COMMANDS else COMMANDS:
        command_module(name).add_parser(sub)
    return parser


def _named_command(argv: Sequence[str]) -> str | None:
    """The command a command line names: its first word that is not a top-level option
    (`--debug`, `-h`, `--help`, none of which takes a value), if it is a command."""
    for word in argv:
        if not word.startswith("-"):
            return word if word in COMMANDS else None
        if word in ("-h", "--help"):
            return None
    return None


def _one_line(message: str) -> str:
    """Control characters (a newline in a key, a path) escaped, so that it is one line."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in message)


def _prog() -> str:
    """The name the user typed: the console script's or `python -m sim`."""
    script = os.path.basename(sys.argv[0]) if sys.argv else ""
    return "lyapunov-arm" if script == "lyapunov-arm" else "python -m sim"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)

    def command() -> int:
        args = build_parser(_prog(), _named_command(argv)).parse_args(argv)
        return int(command_module(args.command).main(args))

    return guarded(command, debug="--debug" in argv)


def guarded(command: Callable[[], int], debug: bool = False) -> int:
    """Run `command` as every command line of the project runs: bad input one line on
    stderr and exit code 2, a run that stops early 1, a signal its own status, NumPy's
    floating-point warnings off stderr; with `debug`, the traceback instead."""
    try:
        with warnings.catch_warnings(), signals_end_the_command():
            # NumPy's floating-point warnings (a state outside D(V) in a sweep) are
            # results the reports state; a command's stderr is its one line or nothing.
            if not debug:
                warnings.simplefilter("ignore", RuntimeWarning)
            return command()
    except (SimError, ParameterError) as err:
        if debug:
            raise
        print(f"error: {_one_line(str(err))}", file=sys.stderr)
        return 1 if isinstance(err, RunFailed) else 2
    except KeyboardInterrupt as err:
        return interrupted(err)
    except BrokenPipeError:  # the reader of stdout went away (`| head`): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
