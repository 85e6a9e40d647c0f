"""`python -m sim render SCENARIO`: an MP4 video of a dynamic run (`sim.outputs.video`)."""

from __future__ import annotations

import argparse
import re
from pathlib import Path
from typing import Any

from sim.choices import VARIANTS
from sim.cli.args import (
    add_law,
    add_scenario,
    check_outputs,
    positive_numbers,
    scenario_of,
    stop_exit,
)
from sim.errors import OptionError
from sim.folders import RENDERS
from sim.laws import law_names
from sim.outputs.names import end_time, exact, join, number
from sim.outputs.video import RenderOptions, render_scenario
from sim.outputs.video.options import CAMERAS
from sim.outputs.video.render import VideoSummary
from sim.scenario import Scenario


def _size(text: str) -> tuple[int, int]:
    """WIDTHxHEIGHT [px] as (width, height); their limits are `RenderOptions`'s to check."""
    match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if match is None:
        raise argparse.ArgumentTypeError(
            f"expected WIDTHxHEIGHT in pixels, e.g. 640x480, got '{text}'"
        )
    return int(match[1]), int(match[2])


def add_parser(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Add the `render` sub-command."""
    p = subparsers.add_parser("render", help="an MP4 video of a dynamic run (headless)")
    add_scenario(p)
    add_law(p)
    p.add_argument(
        "--out", type=Path, help="MP4 path (default renders/NAME-VARIANT-LAW-video[-OPTIONS].mp4)"
    )
    p.add_argument("--fps", type=float, default=30.0, help="video frame rate [1/s] (default 30)")
    p.add_argument(
        "--size",
        type=_size,
        metavar="WxH",
        help="frame size [px], both even (default 640x480; 1280x480 with --compare)",
    )
    p.add_argument(
        "--speed", type=float, default=1.0, help="simulated seconds per video second (default 1)"
    )
    p.add_argument("--t-final", type=float, help="end time [s] (default: the scenario's)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--camera", choices=CAMERAS, default="top", help="view (default top)")
    p.add_argument(
        "--ghost", action="store_true", help="the kinematic solution as a translucent arm"
    )
    p.add_argument(
        "--torque-limit",
        type=positive_numbers,
        metavar="T[,T2,...]",
        help="motor saturation [N m]: one for every joint or one per joint",
    )
    p.add_argument(
        "--html",
        action="store_true",
        help="a page that plays the run in 3D in a browser (slider, speed, free camera) "
        "instead of a video: one HTML file, no server needed",
    )
    p.add_argument(
        "--compare",
        metavar="A,B",
        help=f"two runs side by side, each one of {', '.join(panels())} (a variant or a law "
        "of the scenario)",
    )


def main(args: argparse.Namespace) -> int:
    """`python -m sim render`: 0 when the runs reached t_final, 1 when one stopped early."""
    default_size = (1280, 480) if args.compare is not None else (640, 480)
    width, height = args.size or default_size
    options = RenderOptions(
        fps=args.fps,
        width=width,
        height=height,
        speed=args.speed,
        t_final=args.t_final,
        quiet=args.quiet,
        camera=args.camera,
        ghost=args.ghost,
        torque_limit=args.torque_limit,
    )
    scenario = scenario_of(args)
    if args.html:
        return _replay(scenario, args, options)
    if args.compare is not None:  # '' too: refused by `_panels`, not one video in silence
        return _side_by_side(scenario, _panels(args), args.out, options)
    out = args.out
    if out is None:
        RENDERS.mkdir(exist_ok=True)
        out = RENDERS / default_name(scenario, options, ())
    check_outputs({"--out": out}, scenario)
    summary = render_scenario(scenario, out, options)
    _print(out, summary)
    return 0 if summary.stop is None else 1


def _replay(scenario: Scenario, args: argparse.Namespace, options: RenderOptions) -> int:
    """A page that plays one dynamic run, its ghost the kinematic run's arm with --ghost
    (`sim.outputs.web.replay`)."""
    from sim.outputs.video.ghost import Ghost
    from sim.outputs.web.replay import FRAME_STEP, replay_document, write_replay_page
    from sim.physics.stress import Stress
    from sim.runner import run

    for flag, given in (("--compare", args.compare is not None), ("--size", args.size)):
        if given:
            raise OptionError(f"--html plays one run at any size; {flag} is a video's option")
    out = args.out
    if out is None:
        RENDERS.mkdir(exist_ok=True)
        out = RENDERS / replay_name(scenario, options)
    check_outputs({"--out": out}, scenario)
    stress = Stress(torque_limit=options.torque_limit).for_joints(scenario.geometry.joints)
    result = run(scenario, "dynamic", t_final=options.t_final, stress=stress)
    trajectory = result.trajectory
    ghost = Ghost.of(scenario, float(trajectory.t[-1]), FRAME_STEP) if options.ghost else None
    document = replay_document(scenario, trajectory, ghost)
    write_replay_page(out, document)
    frames = 0 if document.frames is None else document.frames.t.size
    print(
        f"{out}: {frames} frames, t = 0..{trajectory.t[-1]:g} s on MuJoCo, "
        f"{len(document.marks)} marks, {out.stat().st_size} bytes"
    )
    return stop_exit(trajectory.stop)


def replay_name(scenario: Scenario, options: RenderOptions) -> str:
    """The file name of a replay page in renders/: NAME-VARIANT-LAW-replay, then the
    ghost, the end time and the torque limit where given."""
    limit = options.torque_limit
    tokens = (
        "ghost" if options.ghost else "",
        end_time(scenario, options.t_final),
        "" if limit is None else ",".join(map(exact, dict.fromkeys(limit))) + "Nm",
    )
    return (
        join(scenario.name, str(scenario.variant), scenario.law_label, "replay", *tokens) + ".html"
    )


def panels() -> tuple[str, ...]:
    """What --compare may put side by side: the variants and the registered laws."""
    return (*VARIANTS, *law_names())


def _panels(args: argparse.Namespace) -> tuple[str, str]:
    """--compare 'A,B' as two different of `panels()`; the flag that sets what the panels
    differ in (--avoidance for variants, --law for laws) would be overridden: refused."""
    text = args.compare
    names = tuple(v.strip() for v in text.split(","))
    if len(names) != 2 or any(n not in panels() for n in names):
        raise OptionError(f"--compare takes two of {', '.join(panels())} as A,B, got '{text}'")
    if names[0] == names[1]:
        raise OptionError(f"--compare {text}: the same run twice; give two different panels")
    if len({n in VARIANTS for n in names}) == 2:
        raise OptionError(
            f"--compare {text}: two panels differ in one thing, give two variants "
            f"({', '.join(VARIANTS)}) or two laws ({', '.join(law_names())})"
        )
    for flag, choices in (("--avoidance", VARIANTS), ("--law", law_names())):
        if getattr(args, flag[2:]) is not None and set(names) & set(choices):
            raise OptionError(
                f"--compare {text} sets each panel's {flag[2:]}; {flag} cannot be given with it"
            )
    return names[0], names[1]


def _panel(scenario: Scenario, name: str) -> Scenario:
    """The scenario with one variant or law changed."""
    return scenario.with_law(name) if name in law_names() else scenario.with_variant(name)  # type: ignore[arg-type]


def _side_by_side(
    scenario: Scenario, names: tuple[str, str], out: Path | None, options: RenderOptions
) -> int:
    """Two runs in one video (`sim.outputs.video.side_by_side`)."""
    from sim.outputs.video.side_by_side import render_side_by_side

    if out is None:
        RENDERS.mkdir(exist_ok=True)
        out = RENDERS / default_name(scenario, options, names)
    check_outputs({"--out": out}, scenario)
    summary = render_side_by_side([_panel(scenario, n) for n in names], out, options)
    width, height = summary.size
    print(
        f"{out}: {summary.frames} frames {width}x{height} at {options.fps:g} fps, "
        f"{names[0]} left, {names[1]} right"
    )
    for name, panel in zip(names, summary.panels, strict=True):
        _print(Path(f"  {name}"), panel)
    return 0 if all(p.stop is None for p in summary.panels) else 1


def default_name(scenario: Scenario, options: RenderOptions, panels: tuple[str, ...]) -> str:
    """The file name of a render in renders/ (`sim.outputs.names`): NAME-VARIANT-LAW-video,
    the two panels of a side-by-side joined by `+` where the variant or the law goes, then
    each option that differs from `render`'s defaults: the camera, the ghost, the frame
    rate, the frame size, the speed, the end time, the torque limit."""
    name, variant, law = scenario.name, str(scenario.variant), scenario.law_label
    if panels:
        joined = "+".join(panels)
        variant, law = (joined, law) if set(panels) <= set(VARIANTS) else (variant, joined)
    d = RenderOptions()
    size = (2 * d.width, d.height) if panels else (d.width, d.height)
    limit = options.torque_limit
    tokens = (
        "" if options.camera == d.camera else options.camera,
        "ghost" if options.ghost else "",
        "" if options.fps == d.fps else number(options.fps, label="fps"),
        "" if (options.width, options.height) == size else f"{options.width}x{options.height}",
        "" if options.speed == d.speed else number(options.speed, label="speed"),
        end_time(scenario, options.t_final),
        "" if limit is None else ",".join(map(exact, dict.fromkeys(limit))) + "Nm",
    )
    return join(name, variant, law, "video", *tokens) + ".mp4"


def _print(label: Path, summary: VideoSummary) -> None:
    width, height = summary.size
    print(
        f"{label}: {summary.frames} frames {width}x{height} at {summary.fps:g} fps, "
        f"t = 0..{summary.t_simulated:g} s simulated, contacts {summary.contact_count} "
        f"(shown in {summary.contact_frames} frames)"
    )
    if summary.ghost_offset_px is not None:
        print(f"  ghost: at most {max(summary.ghost_offset_px):.1f} px from the arm")
    if summary.stop is not None:
        print(f"  STOPPED: {summary.stop.message}")
