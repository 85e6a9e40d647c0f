"""The command line: a registry of commands, each a module of this package.

Each command module offers `add_parser(subparsers)` and `main(args) -> int` (as
dm_control's suite registers its domains); this module only loops over them, parses and
turns errors into exit codes. Bad input gets one line on stderr naming what is wrong and
what is allowed, exit code 2, and nothing written; a run that stops early (a barrier
crossed, a solver failure) exits 1 after writing its report. `--debug` shows the
traceback of an unexpected error.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Sequence
from typing import NoReturn

from controller import ParameterError
from sim.cli import bench, compare, compare_laws, demo, figure, render, run, stress, sweep, view
from sim.errors import RunFailed, SimError
from sim.signals import interrupted, signals_end_the_command

# In the order `--help` lists them.
COMMANDS = {
    "run": run,
    "figure": figure,
    "compare": compare,
    "compare-laws": compare_laws,
    "stress": stress,
    "demo": demo,
    "bench": bench,
    "render": render,
    "view": view,
    "sweep": sweep,
}


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is a `SimError` (one line, exit code 2)."""

    def error(self, message: str) -> NoReturn:
        raise SimError(f"{self.prog}: {message}")


def build_parser(prog: str = "python -m sim") -> argparse.ArgumentParser:
    """The parser of `python -m sim` (or `lyapunov-arm`) with every registered command."""
    parser = _Parser(prog=prog, description="Lyapunov arm control on MuJoCo physics")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for command in COMMANDS.values():
        command.add_parser(sub)
    return parser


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
    debug = "--debug" in argv
    try:
        with warnings.catch_warnings(), signals_end_the_command():
            # NumPy's floating-point warnings (a state outside D(V) in a sweep) are
            # results the reports state; a command's stderr is its one line or nothing.
            if not debug:
                warnings.simplefilter("ignore", RuntimeWarning)
            args = build_parser(_prog()).parse_args(argv)
            return COMMANDS[args.command].main(args)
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
