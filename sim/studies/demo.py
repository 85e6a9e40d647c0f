"""The main job (`make demo`): the paper's two scenarios and the three-link one, both
modes, into `renders/`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from sim.common import VARIANTS
from sim.outputs.figure import arm_figure, save_figure
from sim.outputs.files import write_json
from sim.outputs.names import output_stem
from sim.outputs.video import RenderOptions, render_scenario
from sim.outputs.video.preview import PreviewSummary, write_preview
from sim.outputs.video.render import VideoSummary
from sim.runner import RunResult, run
from sim.scenario import BUILTIN, Scenario, load_scenario
from sim.studies.compare import compare, output_paths
from sim.studies.comparison import Comparison


def _row(result: RunResult) -> list[str]:
    r = result.report
    s = r.summary
    reach = [("-" if v is None else f"{v:.2f}") for v in s.time_to_reach.values()]
    at = [f"{s.distance_at.get(t, float('nan')):.4f}" for t in ("10", "15")]
    d = s.physics
    return [
        r.scenario,
        r.mode,
        r.avoidance,
        *at,
        *reach,
        "-" if d is None else str(d.contact_count),
        "-" if d is None else f"{min(d.min_clearance.values()):.4f}",
        "-" if d is None or d.max_abs_torque is None else f"{max(d.max_abs_torque):.0f}",
        "ok" if s.stop is None else "STOPPED",
    ]


# When each video's still is taken [s]: mid-swing in Scenario 1, during link 1's
# contact with the left wall in Scenario 2, the three links folding down in Scenario 3.
STILL_AT = {"scenario1": 7.0, "scenario2": 1.2, "scenario3": 2.0}
# The videos cover the span where something happens, at 20 frames a second (the software
# rasteriser's frames are most of the demo's time): Scenario 2's swing along the walls and
# its settling (within 0.01 m by about 6 s), Scenario 1's slow approach at twice real time
# (within 0.05 m by about 14 s), Scenario 3's fold (within 0.05 m by about 7 s). 640x480,
# top view, the kinematic ghost.
VIDEOS = {
    "scenario1": RenderOptions(fps=20.0, speed=2.0, t_final=16.0, ghost=True),
    "scenario2": RenderOptions(fps=20.0, t_final=8.0, ghost=True),
    "scenario3": RenderOptions(fps=20.0, t_final=8.0, ghost=True),
}

HEADER = [
    "scenario", "mode", "avoidance", "d(10) [m]", "d(15) [m]", "reach 0.05 [s]",
    "reach 0.01 [s]", "contacts", "min clearance [m]", "peak |tau| [N m]", "run",
]  # fmt: skip


def table(rows: list[list[str]]) -> str:
    """Rows as an aligned plain-text table."""
    widths = [max(len(r[i]) for r in [HEADER, *rows]) for i in range(len(HEADER))]
    lines = [
        "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in [HEADER, *rows]
    ]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def _names(scenario: Scenario, out: Path) -> dict[str, Path]:
    """The demo's files of one scenario but its comparisons' (`sim.outputs.names`): the
    kinematic report and figure, a dynamic report per variant, the video, its still and
    its preview (`demo`: the demo's own span and frame rate, not `render`'s)."""
    paths = {
        "kinematic": out / f"{output_stem(scenario, 'kinematic')}.json",
        "figure": out / f"{output_stem(scenario, 'figure')}.png",
        "video": out / f"{output_stem(scenario, 'demo')}.mp4",
        "still": out / f"{output_stem(scenario, 'demo', 'still')}.png",
        "preview": out / f"{output_stem(scenario, 'demo', 'preview')}.gif",
    }
    for v in VARIANTS:
        paths[f"dynamic-{v}"] = out / f"{output_stem(scenario.with_variant(v), 'dynamic')}.json"
    return paths


def demo_outputs(out: Path) -> list[Path]:
    """Every file `demo` may write into `out`, to be checked before it starts."""
    paths: list[Path] = []
    for name in BUILTIN:
        scenario = load_scenario(name)
        paths += _names(scenario, out).values()
        paths += [p for v in VARIANTS for p in output_paths(scenario.with_variant(v), out)]
    return paths


@dataclass(frozen=True)
class DemoResult:
    """What the demo made.

    Attributes:
        rows: One row of the summary table per run (`table`).
        comparisons: Per "NAME-VARIANT", the kinematic-against-dynamic comparison.
        videos: Per scenario, its video and the video's animated preview.
    """

    rows: list[list[str]]
    comparisons: dict[str, Comparison]
    videos: dict[str, tuple[VideoSummary, PreviewSummary]]


def demo(out: Path) -> DemoResult:
    """Run everything, write it to `out`, and return what was made.

    Per scenario: the kinematic run and its paper-style figure, dynamic runs with both
    avoidance variants, the kinematic-against-dynamic comparison of each dynamic
    variant that reaches its end (on the dynamic run just made, not a second one), and
    a video of the dynamic run (paper variant, the kinematic ghost beside it) with a
    still from it and its animated preview for the README. The side-by-side videos are
    `make videos`.
    """
    rows = []
    comparisons: dict[str, Comparison] = {}
    videos = {}
    for name in BUILTIN:
        scenario = load_scenario(name)
        paths = _names(scenario, out)
        kinematic = run(scenario, "kinematic")
        write_json(paths["kinematic"], kinematic.report.to_json())
        save_figure(arm_figure(scenario, kinematic.trajectory, "kinematic"), paths["figure"])
        rows.append(_row(kinematic))
        for variant in VARIANTS:
            s = scenario.with_variant(variant)
            dynamic = run(s, "dynamic")
            write_json(paths[f"dynamic-{variant}"], dynamic.report.to_json())
            rows.append(_row(dynamic))
            # Without walls both variants are one controller: compare it once.
            duplicate = variant == "clearance" and s.controller() == scenario.controller()
            if dynamic.ok and not duplicate:
                comparisons[f"{name}-{variant}"] = compare(s, out, dynamic=dynamic.trajectory)
        stills = {STILL_AT[name]: paths["still"]}
        video = render_scenario(scenario, paths["video"], VIDEOS[name], stills)
        videos[name] = (video, write_preview(video.path, paths["preview"]))
    return DemoResult(rows, comparisons, videos)
