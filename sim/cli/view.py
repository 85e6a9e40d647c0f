"""`python -m sim view SCENARIO`: the closed loop live in a window (`sim.outputs.viewer`)."""

from __future__ import annotations

import argparse
from typing import Any

from sim.cli.args import add_law, add_scenario, positive_float, scenario_of, stop_exit
from sim.errors import OptionError
from sim.limits import MAX_VIEW_WALL
from sim.outputs.pacing import MAX_LAG
from sim.outputs.viewer import view_scenario
from sim.scenario import Scenario
from sim.value_checks import require_at_most

DEFAULT_HOST = "127.0.0.1"  # loopback: another address only when the user names it
DEFAULT_PORT = 8765


def add_parser(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Add the `view` sub-command."""
    p = subparsers.add_parser(
        "view",
        help="the closed loop live in MuJoCo's viewer (needs a display), or in a browser (--web)",
    )
    add_scenario(p)
    add_law(p)
    p.add_argument(
        "--speed",
        type=positive_float,
        default=1.0,
        help="simulated seconds per wall-clock second (default 1: real time)",
    )
    p.add_argument("--t-final", type=positive_float, help="end time [s] (default: the scenario's)")
    p.add_argument(
        "--web",
        action="store_true",
        help="serve the view to a browser instead of a window (no display needed); prints "
        "the URL to open, with its token",
    )
    p.add_argument(
        "--host",
        help="with --web: the address to listen on (default 127.0.0.1; reach a remote "
        "machine through an SSH tunnel rather than another address)",
    )
    p.add_argument(
        "--port",
        type=port_number,
        default=DEFAULT_PORT,
        help=f"with --web: the port (default {DEFAULT_PORT}; 0 for any free one)",
    )


def main(args: argparse.Namespace) -> int:
    """`python -m sim view`: 0 when the run reached t_final or the window was closed, 1
    when the run stopped early; 2 without a display. With --web it serves until a signal
    ends it (128 + the signal's number, `sim.signals`); 1 when its run's thread failed,
    2 when it cannot serve or --speed is beyond what the page offers."""
    if not args.web and (args.host is not None or args.port != DEFAULT_PORT):
        raise OptionError("--host and --port are for --web; without it the view is a window")
    scenario = scenario_of(args)
    t_final = scenario.t_final if args.t_final is None else args.t_final
    require_at_most("t_final / speed", t_final / args.speed, MAX_VIEW_WALL, "s of wall time")
    if args.web:
        return _web(scenario, args)
    summary = view_scenario(scenario, speed=args.speed, t_final=args.t_final)
    if summary.closed_at is not None:
        print(f"the window was closed at t = {summary.closed_at:.3f} s")
        return 0
    print(
        f"{scenario.name}: t = 0..{summary.t_simulated:g} s simulated in "
        f"{summary.wall_s:.2f} s at x{args.speed:g}, {summary.steps} physics steps, "
        f"{summary.syncs} syncs, {summary.trail_points} trail points, "
        f"contacts {summary.contact_count}"
    )
    if summary.restarts:
        print(
            f"  behind schedule {summary.restarts} times by over {MAX_LAG:g} s: "
            f"the physics ran slower than x{args.speed:g}"
        )
    return stop_exit(summary.stop)


def port_number(text: str) -> int:
    """A TCP port, 0 to 65535 (0: any free one)."""
    if not text.strip().isdigit() or int(text) > 65535:
        raise argparse.ArgumentTypeError(f"expected a port 0..65535, got '{text}'")
    return int(text)


def _web(scenario: Scenario, args: argparse.Namespace) -> int:
    """`view --web`: served until Ctrl-C, SIGTERM or SIGHUP (`sim.outputs.web.live`)."""
    from sim.outputs.web.feed import MAX_SPEED
    from sim.outputs.web.live import serve_live

    if args.speed > MAX_SPEED:
        raise OptionError(f"--speed {args.speed:g}: with --web at most {MAX_SPEED:g}")
    host = DEFAULT_HOST if args.host is None else args.host
    serve_live(scenario, host, args.port, args.speed, args.t_final, report=_say)
    return 0


def _say(line: str) -> None:
    print(line, flush=True)
