"""What the videos show: framing, the kinematic ghost, the side-by-side video, the HUD."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import mediapy
import mujoco
import numpy as np
import pytest

import sim.outputs.video
from sim import Scenario
from sim.cli import main
from sim.outputs.video import RenderOptions
from sim.outputs.video.framing import Extent, place_camera
from sim.outputs.video.overlay import Painter, Projection
from sim.outputs.video.render import Plan, film, reach_of, render_run
from sim.outputs.video.scene import CAMERA, open_renderer, render_model
from sim.outputs.video.side_by_side import render_side_by_side
from sim.studies.demo import STILL_AT

ARM = ("link1_visual", "link2_visual", "elbow_visual")
FILLED = 0.95  # share of a canonical frame's pixels that show a geom, not the sky


def read_video(path: Path) -> Any:
    sim.outputs.video.use_project_ffmpeg()
    return mediapy.read_video(path)


@pytest.mark.parametrize("name", ["scenario1", "scenario2"])
def test_a_canonical_frame_is_filled_and_the_arm_spans_a_third_of_it(
    name: str, scenario1: Scenario, scenario2: Scenario, tmp_path: Path
) -> None:
    """The demo's video options (at 2 fps), the frame of its still: geoms cover at least
    95 % of the pixels (floor, walls, arm; no void), and the arm's pixels span at least a
    third of the frame's width or height."""
    scenario = {"scenario1": scenario1, "scenario2": scenario2}[name]
    options = RenderOptions(fps=2.0, quiet=True, ghost=True)
    plan = Plan.of(scenario, options)
    reached = reach_of(scenario, plan, None) if scenario.rectangle is None else None
    model = render_model(scenario, options, reached)
    renderer = open_renderer(model, options.width, options.height)
    snapshots: list[mujoco.MjData] = []
    try:
        render_run(scenario, tmp_path / "v.mp4", options, renderer, snapshots)
        seen = Painter(renderer, scenario).geoms_seen(snapshots[round(STILL_AT[name] * 2)])
    finally:
        renderer.close()
    assert np.count_nonzero(seen >= 0) / seen.size >= FILLED
    arm = np.isin(seen, [model.geom(g).id for g in ARM])
    rows, cols = np.nonzero(arm)
    span = max(
        (cols.max() - cols.min() + 1) / seen.shape[1],
        (rows.max() - rows.min() + 1) / seen.shape[0],
    )
    assert span >= 1 / 3, span


def test_the_top_camera_frames_the_box_right_of_the_text_box(scenario2: Scenario) -> None:
    """Corners of the framed box project inside the frame, right of the reserved strip,
    and the box fills the frame's height to within the margin."""
    model = render_model(scenario2, RenderOptions())
    extent = Extent((0.0, 3.0), (0.0, 6.0))
    place_camera(model, CAMERA, extent, "top", 640 / 480, reserved_left=0.25)
    corners = np.array([[x, y, 0.0] for x in extent.x for y in extent.y])
    px = Projection(model, 640, 480).pixels(corners)
    assert np.all(px[:, 0] >= 0.25 * 640 - 1) and np.all(px[:, 0] <= 640)
    height = px[:, 1].max() - px[:, 1].min()
    assert 480 / 1.1 < height <= 480


@pytest.fixture(scope="module")
def ghost_offsets(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict[str, Any]]:
    """Scenario 2 to t = 2 s with the ghost, both variants, at 15 fps."""
    from sim.scenario import load_scenario

    folder = tmp_path_factory.mktemp("ghost")
    options = RenderOptions(fps=15.0, t_final=2.0, quiet=True, ghost=True)
    out = {}
    for variant in ("paper", "clearance"):
        s = load_scenario("scenario2").with_variant(variant)
        out[variant] = sim.outputs.video.render_scenario(s, folder / f"{variant}.mp4", options)
    return out


def test_the_ghost_parts_from_the_arm_where_it_touches_the_wall(
    ghost_offsets: dict[str, dict[str, Any]],
) -> None:
    """Paper variant: in the frames of link 1's contact with the left wall the ghost's
    elbow or end-effector is more than 3 px from the physics arm's, before it within 2."""
    summary = ghost_offsets["paper"]
    offsets = np.array(summary["ghost_offset_px"])
    t = np.arange(len(offsets)) / 15.0
    start, end = summary["contact_intervals"][0]
    assert 1.0 < start < end
    assert np.max(offsets[t < start - 0.2]) <= 2.0
    assert np.max(offsets[(t >= start) & (t <= end)]) > 3.0


def test_the_ghost_coincides_with_the_arm_in_the_clearance_variant(
    ghost_offsets: dict[str, dict[str, Any]],
) -> None:
    """Clearance variant (no contact): every frame's ghost is within 2 px of the arm."""
    summary = ghost_offsets["clearance"]
    assert summary["contact_count"] == 0
    assert len(summary["ghost_offset_px"]) == summary["frames"] == 31
    assert max(summary["ghost_offset_px"]) <= 2.0


def test_a_side_by_side_video_has_both_panels_one_clock_and_the_longer_runs_frames(
    scenario2: Scenario, tmp_path: Path
) -> None:
    """At 500 N m the paper's law crosses W4 at 0.038 s and the filter runs to 1 s: the
    video has the filter's 11 frames at 10 fps, 320 px wide (two panels of 160); the left
    half holds the stopped run's last frame while the right half moves."""
    options = RenderOptions(
        fps=10.0, width=320, height=120, t_final=1.0, quiet=True, torque_limit=(500.0, 500.0)
    )
    s = scenario2.with_variant("clearance")
    out = tmp_path / "pair.mp4"
    summary = render_side_by_side([s, s.with_law("cbf")], out, options)
    left, right = summary["panels"]
    assert left["stop"] is not None and left["frames"] == 1
    assert right["stop"] is None and right["frames"] == 11
    video = read_video(out)
    assert video.shape == (11, 120, 320, 3) and summary["frames"] == 11
    frames = video.astype(float)
    assert np.abs(frames[10, :, :160] - frames[3, :, :160]).mean() < 1.0
    assert np.abs(frames[10, :, 160:] - frames[3, :, 160:]).mean() > 1.0


def test_the_hud_shows_clearance_and_each_motor_against_its_limit(
    scenario2: Scenario, tmp_path: Path
) -> None:
    """Under a 500 N m limit, after 0.5 s of the filter: the lines name the smallest
    clearance so far (the sensors' minimum, > 0) and |tau_j| of 500 for both motors, as
    applied by MuJoCo at that step."""
    options = RenderOptions(
        fps=10.0, width=320, height=240, t_final=0.5, quiet=True, torque_limit=(500.0, 500.0)
    )
    s = scenario2.with_variant("clearance").with_law("cbf")
    model = render_model(s, options)
    renderer = open_renderer(model, options.width, options.height)
    snapshots: list[mujoco.MjData] = []
    try:
        take = film(s, options, Plan.of(s, options), _Nowhere(), renderer, snapshots)
    finally:
        renderer.close()
    data, recorder = snapshots[-1], take.recorder
    texts = [text for text, _ in recorder.hud_lines(data)]
    assert texts[0] == "scenario2 clearance cbf" and texts[1] == "t = 0.50 s"
    assert texts[3] == f"clearance {recorder.clearance:.4f} m" and recorder.clearance > 0
    for j in range(2):
        assert texts[4 + j] == f"tau{j + 1} {abs(data.actuator_force[j]):5.0f}/500 N m"
    assert texts[-1] == "contacts 0"


class _Nowhere:
    """A sink that drops the frames."""

    def add_image(self, image: Any) -> None:
        """Drop it."""


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["render", "scenario2", "--compare", "paper"], "--compare takes two of"),
        (["render", "scenario2", "--compare", "paper,fast"], "--compare takes two of"),
        (
            ["render", "scenario2", "--compare", "paper,clearance", "--size", "642x480"],
            "multiple of 4",
        ),
        (["render", "scenario2", "--camera", "side"], "invalid choice"),
    ],
)
def test_a_bad_side_by_side_or_camera_is_one_line_and_exit_code_2(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Bad --compare, --size or --camera: exit 2, one line naming it, no file."""
    out = tmp_path / "x.mp4"
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
    assert not out.exists()
