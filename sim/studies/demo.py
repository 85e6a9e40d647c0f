"""The main job (`make demo`): the paper's two scenarios, the three-link one and the
pillar example, both modes, and the drone crossing the pillar example's room, into
`renders/`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from sim.choices import VARIANTS
from sim.folders import MODELS_DIR
from sim.outputs.figure import arm_figure, save_figure
from sim.outputs.files import write_json
from sim.outputs.names import join, output_stem
from sim.outputs.video import RenderOptions, render_scenario
from sim.outputs.video.ghost import Ghost
from sim.outputs.video.preview import PreviewSummary, write_preview
from sim.outputs.video.render import VideoSummary
from sim.outputs.video.side_by_side import SideBySideSummary, render_side_by_side
from sim.outputs.web.replay import FRAME_STEP, replay_document, write_replay_json
from sim.runner import RunResult, run
from sim.scenario import BUILTIN, Scenario, load_scenario
from sim.studies.model_comparison import Comparison
from sim.studies.model_comparison_files import compare, output_paths
from sim.studies.parallel import map_cleaning_up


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


# The example scenarios the demo runs like the built-in ones (but for the comparisons of
# kinematic against dynamic, which Scenario 2's room already has): the pillar on the
# end-effector's way (`docs/obstacles.md`).
EXAMPLES = (MODELS_DIR / "examples" / "scenario2-pillar.toml",)
# The drone that crosses the pillar example's room, the paper's law beside the CBF law on
# the clearance variant: the one lets it pass, the other is pushed down by it.
CROSSING = MODELS_DIR / "examples" / "scenario2-crossing.toml"
CROSSING_PANELS = ("lyapunov", "cbf")

# When each video's still is taken [s]: mid-swing in Scenario 1, during link 1's
# contact with the left wall in Scenario 2, the three links folding down in Scenario 3,
# link 2's tip passing the pillar in the pillar example (7.9 cm from it at 0.97 s).
STILL_AT = {"scenario1": 7.0, "scenario2": 1.2, "scenario3": 2.0, "scenario2-pillar": 1.0}
# The videos cover the span where something happens, at 20 frames a second (the software
# rasteriser's frames are most of the demo's time): Scenario 2's swing along the walls and
# its settling (within 0.01 m by about 6 s), Scenario 1's slow approach at twice real time
# (within 0.05 m by about 14 s), Scenario 3's fold (within 0.05 m by about 7 s). 640x480,
# top view, the kinematic ghost.
VIDEOS = {
    "scenario1": RenderOptions(fps=20.0, speed=2.0, t_final=16.0, ghost=True),
    "scenario2": RenderOptions(fps=20.0, t_final=8.0, ghost=True),
    "scenario3": RenderOptions(fps=20.0, t_final=8.0, ghost=True),
    "scenario2-pillar": RenderOptions(fps=20.0, t_final=8.0, ghost=True),
}
# The crossing: the drone comes level with the target at t = 2.6 s and pushes the CBF
# law's arm down the right wall until its run stops at 6.2 s. 1280x480, no ghost.
CROSSING_VIDEO = RenderOptions(fps=20.0, width=1280, height=480, t_final=8.0)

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
    its preview (`demo`: the demo's own span and frame rate, not `render`'s), and the
    browser replay's scene document of its own variant's dynamic run."""
    paths = {
        "kinematic": out / f"{output_stem(scenario, 'kinematic')}.json",
        "figure": out / f"{output_stem(scenario, 'figure')}.png",
        "video": out / f"{output_stem(scenario, 'demo')}.mp4",
        "still": out / f"{output_stem(scenario, 'demo', 'still')}.png",
        "preview": out / f"{output_stem(scenario, 'demo', 'preview')}.gif",
        "replay": out / f"{output_stem(scenario, 'replay')}.json",
    }
    for v in VARIANTS:
        paths[f"dynamic-{v}"] = out / f"{output_stem(scenario.with_variant(v), 'dynamic')}.json"
    return paths


def _crossing_names(out: Path) -> tuple[Scenario, dict[str, Path]]:
    """The crossing scenario on the clearance variant, and its side-by-side video's and
    preview's paths (the law part of the name the two panels, `sim.outputs.names`)."""
    scenario = load_scenario(str(CROSSING)).with_variant("clearance")
    stem = join(scenario.name, scenario.variant, "+".join(CROSSING_PANELS), "demo")
    return scenario, {"video": out / f"{stem}.mp4", "preview": out / f"{stem}-preview.gif"}


def _sources() -> list[tuple[str, bool]]:
    """Each scenario the demo runs (a built-in's name or a file's path), and whether it
    compares its models."""
    return [(name, True) for name in BUILTIN] + [(str(path), False) for path in EXAMPLES]


def demo_outputs(out: Path) -> list[Path]:
    """Every file `demo` may write into `out`, to be checked before it starts."""
    paths: list[Path] = []
    for source, compared in _sources():
        scenario = load_scenario(source)
        paths += _names(scenario, out).values()
        if compared:
            paths += [p for v in VARIANTS for p in output_paths(scenario.with_variant(v), out)]
    paths += _crossing_names(out)[1].values()
    return paths


@dataclass(frozen=True)
class DemoResult:
    """What the demo made.

    Attributes:
        rows: One row of the summary table per run (`table`).
        comparisons: Per "NAME-VARIANT", the kinematic-against-dynamic comparison.
        videos: Per scenario, its video and the video's animated preview.
        crossing: The crossing scenario's side-by-side video and its preview.
    """

    rows: list[list[str]]
    comparisons: dict[str, Comparison]
    videos: dict[str, tuple[VideoSummary, PreviewSummary]]
    crossing: tuple[SideBySideSummary, PreviewSummary]


@dataclass(frozen=True)
class _Part:
    """One of the demo's independent parts, as plain data for a worker process: a
    scenario's runs, figure, comparisons and video (`source` a built-in's name or a
    file's path), or (`source` None) the crossing's side-by-side video."""

    out: Path
    source: str | None = None
    compared: bool = False


@dataclass(frozen=True)
class _Made:
    """What one part made (`DemoResult`'s fields, for one scenario or the crossing)."""

    rows: list[list[str]]
    comparisons: dict[str, Comparison]
    video: tuple[VideoSummary, PreviewSummary] | None = None
    crossing: tuple[SideBySideSummary, PreviewSummary] | None = None


def _make(part: _Part) -> _Made:
    """Run one part and write its files."""
    out = part.out
    if part.source is None:
        crossing, crossing_paths = _crossing_names(out)
        panels = [crossing.with_law(law) for law in CROSSING_PANELS]
        both = render_side_by_side(panels, crossing_paths["video"], CROSSING_VIDEO)
        return _Made([], {}, crossing=(both, write_preview(both.path, crossing_paths["preview"])))
    scenario = load_scenario(part.source)
    name = scenario.name
    paths = _names(scenario, out)
    kinematic = run(scenario, "kinematic")
    write_json(paths["kinematic"], kinematic.report)
    save_figure(arm_figure(scenario, kinematic.trajectory, "kinematic"), paths["figure"])
    rows = [_row(kinematic)]
    comparisons: dict[str, Comparison] = {}
    for variant in VARIANTS:
        s = scenario.with_variant(variant)
        dynamic = run(s, "dynamic")
        write_json(paths[f"dynamic-{variant}"], dynamic.report)
        rows.append(_row(dynamic))
        if variant == scenario.variant:
            t_end = float(dynamic.trajectory.t[-1])
            ghost = Ghost.of(scenario, t_end, FRAME_STEP)
            write_replay_json(paths["replay"], replay_document(s, dynamic.trajectory, ghost))
        # Without walls both variants are one controller: compare it once.
        duplicate = variant == "clearance" and s.controller() == scenario.controller()
        if part.compared and dynamic.ok and not duplicate:
            comparisons[f"{name}-{variant}"] = compare(s, out, dynamic=dynamic.trajectory)
    stills = {STILL_AT[name]: paths["still"]}
    video = render_scenario(scenario, paths["video"], VIDEOS[name], stills)
    return _Made(rows, comparisons, video=(video, write_preview(video.path, paths["preview"])))


def demo(out: Path, workers: int | None = None) -> DemoResult:
    """Run everything, write it to `out`, and return what was made.

    Per scenario: the kinematic run and its paper-style figure, dynamic runs with both
    avoidance variants, the kinematic-against-dynamic comparison of each dynamic
    variant that reaches its end (on the dynamic run just made, not a second one; not
    for the examples), and a video of the dynamic run (paper variant, the kinematic
    ghost beside it) with a still from it and its animated preview for the README, and
    the scene document of that run for the browser replay (`sim.outputs.web.replay`). Then
    the crossing scenario's two laws side by side, with its preview. The other
    side-by-side videos are `make videos`.

    The scenarios and the crossing are independent parts, each writing files of its own,
    run on `workers` processes (default: the machine's cores; 1 runs here), the longest
    first; what each part makes does not depend on where it ran.
    """
    parts = [_Part(out), *(_Part(out, source, compared) for source, compared in _sources())]
    made = map_cleaning_up(_make, parts, workers)
    rows: list[list[str]] = []
    comparisons: dict[str, Comparison] = {}
    videos = {}
    for part, m in zip(parts[1:], made[1:], strict=True):
        assert m.video is not None
        rows += m.rows
        comparisons |= m.comparisons
        videos[load_scenario(str(part.source)).name] = m.video
    assert made[0].crossing is not None
    return DemoResult(rows, comparisons, videos, made[0].crossing)
