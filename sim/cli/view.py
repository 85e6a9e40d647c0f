"""`python -m sim view SCENARIO`: the closed loop live in a window (`sim.outputs.viewer`)."""

from __future__ import annotations

import argparse
from typing import Any

from sim.cli.args import add_law, add_scenario, positive_float, scenario_of
from sim.limits import MAX_VIEW_WALL
from sim.outputs.viewer import MAX_LAG, view_scenario
from sim.value_checks import require_at_most


def add_parser(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Add the `view` sub-command."""
    p = subparsers.add_parser(
        "view", help="the closed loop live in MuJoCo's viewer (needs a display)"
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


def main(args: argparse.Namespace) -> int:
    """`python -m sim view`: 0 when the run reached t_final or the window was closed, 1
    when the run stopped early; 2 without a display."""
    scenario = scenario_of(args)
    t_final = scenario.t_final if args.t_final is None else args.t_final
    require_at_most("t_final / speed", t_final / args.speed, MAX_VIEW_WALL, "s of wall time")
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
    if summary.stop is not None:
        print(f"  STOPPED: {summary.stop.message}")
    return 0 if summary.stop is None else 1
