"""What the videos show: framing, the kinematic ghost, the side-by-side video, the HUD."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import mediapy
import mujoco
import numpy as np
import pytest

import sim.outputs.video
from helpers import THREE_LINKS, three_links
from sim import Scenario
from sim.cli import main
from sim.outputs.video import RenderOptions
from sim.outputs.video.framing import Extent, place_camera
from sim.outputs.video.ghost import Ghost
from sim.outputs.video.options import HUD_COLUMNS, MOTOR_ROWS, hud_rows, hud_width
from sim.outputs.video.overlay import ALERT_RGB, TEXT_RGB, Painter, Projection
from sim.outputs.video.recorder import Recorder
from sim.outputs.video.render import Plan, Take, film, reach_of, render_run
from sim.outputs.video.scene import CAMERA, HUD_GAP, open_renderer, render_model, shown_geom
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
    third of the frame's width or height. The camera frames the whole run's reach; the
    video is filmed only up to the still's frame (the frames before it are the same)."""
    scenario = {"scenario1": scenario1, "scenario2": scenario2}[name]
    options = RenderOptions(fps=2.0, quiet=True, ghost=True)
    plan = Plan.of(scenario, options)
    reached = reach_of(scenario, plan, None) if scenario.rectangle is None else None
    model = render_model(scenario, options, reached)
    renderer = open_renderer(model, options.width, options.height)
    still = round(STILL_AT[name] * 2)
    snapshots: list[mujoco.MjData] = []
    try:
        up_to_still = replace(options, t_final=(still + 1) / options.fps)
        render_run(scenario, tmp_path / "v.mp4", up_to_still, renderer, snapshots)
        seen = Painter(renderer, scenario).geoms_seen(snapshots[still])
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


def test_the_perspective_camera_frames_the_box_right_of_the_text_box(
    scenario2: Scenario,
) -> None:
    """From the side, the box's corners still project inside the frame and right of the
    reserved strip, and its centre lands at the middle of the rest of the frame (to 5 %
    of the width: the foreshortening moves it a little)."""
    model = render_model(scenario2, RenderOptions(camera="perspective"))
    extent = Extent((0.0, 3.0), (0.0, 6.0))
    place_camera(model, CAMERA, extent, "perspective", 640 / 480, reserved_left=0.25)
    corners = np.array([[x, y, 0.0] for x in extent.x for y in extent.y])
    projection = Projection(model, 640, 480)
    px = projection.pixels(corners)
    assert np.all(px[:, 0] >= 0.25 * 640) and np.all(px[:, 0] <= 640)
    assert np.all(px[:, 1] >= 0) and np.all(px[:, 1] <= 480)
    centre = projection.pixels(np.array([[1.5, 3.0, 0.0]]))[0]
    assert abs(centre[0] - (0.25 + 0.75 / 2) * 640) < 0.05 * 640


def test_a_ghost_with_one_frame_renders(scenario1: Scenario, tmp_path: Path) -> None:
    """A frame step longer than the run (0.1 fps, 5 s): one frame, ghost and all."""
    options = RenderOptions(fps=0.1, width=64, height=48, t_final=5.0, quiet=True, ghost=True)
    summary = sim.outputs.video.render_scenario(scenario1, tmp_path / "one.mp4", options)
    assert summary.frames == 1 and len(summary.ghost_offset_px) == 1


@pytest.fixture(scope="module")
def ghost_offsets(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict[str, Any]]:
    """Scenario 2 to t = 2 s with the ghost, both variants, at 10 fps."""
    from sim.scenario import load_scenario

    folder = tmp_path_factory.mktemp("ghost")
    options = RenderOptions(fps=10.0, t_final=2.0, quiet=True, ghost=True)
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
    offsets = np.array(summary.ghost_offset_px)
    t = np.arange(len(offsets)) / 10.0
    start, end = summary.contact_intervals[0]
    assert 1.0 < start < end
    assert np.max(offsets[t < start - 0.2]) <= 2.0
    assert np.max(offsets[(t >= start) & (t <= end)]) > 3.0


def test_the_ghost_coincides_with_the_arm_in_the_clearance_variant(
    ghost_offsets: dict[str, dict[str, Any]],
) -> None:
    """Clearance variant (no contact): every frame's ghost is within 2 px of the arm."""
    summary = ghost_offsets["clearance"]
    assert summary.contact_count == 0
    assert len(summary.ghost_offset_px) == summary.frames == 21
    assert max(summary.ghost_offset_px) <= 2.0


PAIR = RenderOptions(
    fps=10.0, width=320, height=120, t_final=1.0, quiet=True, torque_limit=(500.0, 500.0)
)


@pytest.fixture(scope="module")
def filter_alone(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """The filter's run of the side-by-side test rendered alone, at a panel's size: the
    frames of its video (the same for either side)."""
    from sim.scenario import load_scenario

    cbf = load_scenario("scenario2").with_variant("clearance").with_law("cbf")
    path = tmp_path_factory.mktemp("alone") / "alone.mp4"
    alone = sim.outputs.video.render_scenario(cbf, path, replace(PAIR, width=160))
    return read_video(Path(alone.path)).astype(float)


@pytest.mark.parametrize("stopped", ["left", "right"])
def test_a_side_by_side_video_has_both_panels_one_clock_and_the_longer_runs_frames(
    stopped: str, scenario2: Scenario, tmp_path: Path, filter_alone: Any
) -> None:
    """At 500 N m the paper's law crosses W4 at 0.038 s (one frame) and the filter runs to
    1 s: on either side, the video has the filter's 11 frames, 320 px wide; the stopped
    half holds its frame, and the moving half's frame i is the filter's own frame i
    rendered alone (nearer it than its neighbours: one clock)."""
    s = scenario2.with_variant("clearance")
    paper, cbf = s, s.with_law("cbf")
    panels = [paper, cbf] if stopped == "left" else [cbf, paper]
    summary = render_side_by_side(panels, tmp_path / "pair.mp4", PAIR)
    shown = dict(zip(("left", "right"), summary.panels, strict=True))
    moving = "right" if stopped == "left" else "left"
    assert shown[stopped].stop is not None and shown[stopped].frames == 1
    assert shown[moving].stop is None and shown[moving].frames == 11
    video = read_video(tmp_path / "pair.mp4").astype(float)
    assert video.shape == (11, 120, 320, 3) and summary.frames == 11
    halves = {"left": slice(0, 160), "right": slice(160, 320)}
    still, moves = video[:, :, halves[stopped]], video[:, :, halves[moving]]
    assert np.abs(still[10] - still[3]).mean() < 1.0
    assert np.abs(moves[10] - moves[3]).mean() > 1.0
    for i in (2, 5, 8):
        errors = [np.abs(moves[i] - filter_alone[j]).mean() for j in range(11)]
        assert int(np.argmin(errors)) == i


def test_the_hud_shows_clearance_and_each_motor_against_its_limit(
    scenario2: Scenario, tmp_path: Path
) -> None:
    """The filter under 500 N m, at t = 0.5 s: two title lines, the time, the smallest
    clearance so far (> 0), |tau_j| as MuJoCo applied it against 500 N m, no contact;
    every line fits the box."""
    s = scenario2.with_variant("clearance").with_law("cbf")
    data, recorder = _filmed(s, replace(PAIR, width=320, height=240, t_final=0.5))
    lines = recorder.hud_lines(data)
    texts = [text for text, _ in lines]
    assert texts[:3] == ["scenario2", "clearance, cbf", "t = 0.50 s"]
    assert texts[4] == f"clearance {recorder.clearance:.4f} m" and recorder.clearance > 0
    for j in range(2):
        assert texts[5 + j] == f"tau{j + 1} {abs(data.actuator_force[j]):5.0f}/500 N m"
        assert lines[5 + j][1] == TEXT_RGB  # below the limit
    assert texts[-1] == "contacts 0"
    assert all(len(text) <= HUD_COLUMNS for text in texts) and len(lines) <= hud_rows(2)


def test_a_motor_at_its_limit_is_shown_in_the_alert_colour(scenario2: Scenario) -> None:
    """The paper's law asks for thousands of N m at once: at 500 N m both motors saturate
    in the first frames, and their lines turn to the alert colour."""
    data, recorder = _filmed(
        scenario2.with_variant("clearance"), replace(PAIR, fps=200.0, t_final=0.03)
    )
    lines = recorder.hud_lines(data)
    assert np.all(np.abs(data.actuator_force) == 500.0)
    assert [colour for _, colour in lines[5:7]] == [ALERT_RGB, ALERT_RGB]
    assert lines[1][0] == "clearance, lyapunov"  # the longest label of a built-in
    assert all(len(text) <= HUD_COLUMNS for text, _ in lines)


def _filmed(scenario: Scenario, options: RenderOptions) -> tuple[mujoco.MjData, Recorder]:
    """The last frame's MjData of a film of `scenario`, and its recorder."""
    model = render_model(scenario, options)
    renderer = open_renderer(model, options.width, options.height)
    snapshots: list[mujoco.MjData] = []
    try:
        take = film(scenario, options, Plan.of(scenario, options), _Nowhere(), renderer, snapshots)
    finally:
        renderer.close()
    return snapshots[-1], take.recorder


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


def test_the_committed_preview_keeps_the_contact_red() -> None:
    """Scenario 2's preview: the frames of link 1's contact (t = 1.2 and 1.4 s at 10 fps)
    hold hundreds more strongly red pixels than a frame before it (t = 0.5 s): the
    palette keeps the overlay's colours."""
    from PIL import Image

    from sim.folders import ROOT

    def red(frame: int) -> int:
        gif.seek(frame)
        rgb = np.asarray(gif.convert("RGB")).astype(int)
        r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
        return int(np.count_nonzero((r > 180) & (g < 80) & (b < 80)))

    with Image.open(ROOT / "renders" / "scenario2-paper-lyapunov-demo-preview.gif") as gif:
        before = red(5)
        assert red(12) > before + 300 and red(14) > before + 300


def test_a_default_video_name_says_each_option_that_changed_the_video() -> None:
    """NAME-VARIANT-LAW-video, the panels of a side-by-side joined by + in the place they
    vary, then each option that is not render's default; never the demo's name."""
    from sim.cli.render import default_name
    from sim.scenario import load_scenario

    s = load_scenario("scenario2")
    limited = RenderOptions(torque_limit=(500.0, 500.0))
    pair = RenderOptions(width=1280)
    assert default_name(s, RenderOptions(), ()) == "scenario2-paper-lyapunov-video.mp4"
    assert default_name(s.with_variant("clearance"), limited, ()) == (
        "scenario2-clearance-lyapunov-video-500Nm.mp4"
    )
    assert default_name(s, RenderOptions(camera="perspective", fps=10.0), ()) == (
        "scenario2-paper-lyapunov-video-perspective-fps10.mp4"
    )
    assert default_name(s.with_law("cbf"), pair, ("paper", "clearance")) == (
        "scenario2-paper+clearance-cbf-video.mp4"
    )
    assert default_name(s.with_variant("clearance"), pair, ("lyapunov", "cbf")) == (
        "scenario2-clearance-lyapunov+cbf-video.mp4"
    )


THREE = RenderOptions(fps=5.0, width=320, height=240, t_final=1.0, quiet=True, ghost=True)


@pytest.fixture(scope="module", params=["room", "open"])
def three_link_film(request: pytest.FixtureRequest) -> tuple[Scenario, Take, list[mujoco.MjData]]:
    """The generated three-link arm filmed for 1 s with the ghost, 6 frames of 320x240,
    in Scenario 2's room and without a room: its take and each frame's MjData."""
    scenario = three_links(room=request.param == "room")
    snapshots: list[mujoco.MjData] = []
    take = film(scenario, THREE, Plan.of(scenario, THREE), _Nowhere(), snapshots=snapshots)
    return scenario, take, snapshots


def test_a_three_link_ghost_stays_on_the_arm_where_the_physics_follows_the_kinematics(
    three_link_film: tuple[Scenario, Take, list[mujoco.MjData]],
) -> None:
    """No contact: in every frame each of the ghost's link ends (two joints and the
    end-effector) is within 2 px of the physics arm's."""
    _, take, snapshots = three_link_film
    assert len(snapshots) == len(take.recorder.ghost_px) == 6
    assert take.recorder.contact_count == 0
    assert max(take.recorder.ghost_px) <= 2.0


def test_the_three_link_ghost_draws_a_capsule_per_link_and_a_sphere_per_joint(
    three_link_film: tuple[Scenario, Take, list[mujoco.MjData]],
) -> None:
    """In the last frame: three capsules, each from where the physics arm's link starts
    to where it ends (link 1 off the shoulder axis by the MJCF's start), to 1 cm, and a
    sphere on each of the two joints between links."""
    scenario, take, snapshots = three_link_film
    ghost, data = take.recorder.painter.ghost, snapshots[-1]
    assert isinstance(ghost, Ghost)
    model = take.recorder.painter.renderer.model
    scene = mujoco.MjvScene(model, maxgeom=10)
    ghost.draw(scene, data.time)
    ends = np.concatenate(
        (data.xpos[model.jnt_bodyid[1:]], data.site_xpos[take.recorder.ee][None])
    )
    root = scenario.arm.link1_start / scenario.geometry.lengths[0] * ends[0]
    starts = np.concatenate((root[None], ends[:-1]))
    geoms = [scene.geoms[i] for i in range(scene.ngeom)]
    capsules = [g for g in geoms if g.type == mujoco.mjtGeom.mjGEOM_CAPSULE]
    spheres = [g for g in geoms if g.type == mujoco.mjtGeom.mjGEOM_SPHERE]
    assert len(capsules) == 3 and len(spheres) == 2
    for capsule, start, end in zip(capsules, starts, ends, strict=True):
        half = capsule.mat.reshape(3, 3)[:, 2] * capsule.size[2]  # a connector runs along z
        drawn = sorted(
            (capsule.pos - half, capsule.pos + half), key=lambda e: np.linalg.norm(e - start)
        )
        assert np.linalg.norm(drawn[0] - start) < 0.01 and np.linalg.norm(drawn[1] - end) < 0.01
    for sphere, joint in zip(spheres, ends[:-1], strict=True):
        assert np.linalg.norm(sphere.pos - joint) < 0.01


def test_the_camera_keeps_every_link_end_of_a_three_link_arm_in_the_frame(
    three_link_film: tuple[Scenario, Take, list[mujoco.MjData]],
) -> None:
    """In every frame the shoulder and the three link ends of the arm and of its ghost
    project inside the frame, right of the text box; without a room the arm's reach
    spans at least 60 % of the frame's height or of the width beside the text box."""
    scenario, take, snapshots = three_link_film
    recorder = take.recorder
    model, ghost = recorder.painter.renderer.model, recorder.painter.ghost
    assert ghost is not None
    points = []
    for data in snapshots:
        # Each hinge's body starts at its joint: the shoulder, then the far end of link k.
        points += [data.xpos[model.jnt_bodyid], data.site_xpos[recorder.ee][None]]
        points.append(ghost.joints(data.time))
    px = recorder.painter.projection.pixels(np.concatenate(points))
    left = hud_width(THREE.height) + HUD_GAP
    assert np.all(px[:, 0] >= left) and np.all(px[:, 0] <= THREE.width)
    assert np.all(px[:, 1] >= 0) and np.all(px[:, 1] <= THREE.height)
    if scenario.rectangle is None:
        span = np.ptp(px, axis=0) / (THREE.width - left, THREE.height)
        assert max(span) >= 0.6, span


def test_the_text_box_shows_every_motor_of_a_three_link_arm(
    three_link_film: tuple[Scenario, Take, list[mujoco.MjData]],
) -> None:
    """A line per motor, tau1..tau3 as MuJoCo applied them, and every line fits the box
    of a three-motor arm."""
    _, take, snapshots = three_link_film
    data = snapshots[-1]
    lines = take.recorder.hud_lines(data)
    texts = [text for text, _ in lines]
    assert texts[5:8] == [f"tau{j + 1} {abs(data.actuator_force[j]):7.0f} N m" for j in range(3)]
    assert texts[-1] == "contacts 0" and len(lines) <= hud_rows(3)
    assert all(len(text) <= HUD_COLUMNS for text in texts)


def test_the_torques_of_an_arm_of_more_motors_than_rows_are_two_lines(tmp_path: Path) -> None:
    """Six motors, more than `MOTOR_ROWS`: the text box holds the motor of the largest
    |tau| and how many of the six are at a limit (none: no limit), and fits its rows."""
    from sim.scenario import parse_scenario

    document = {k: v for k, v in THREE_LINKS.items() if k != "rectangle"}
    document |= {
        "arm": {"lengths": [1.0] * 6},
        "target": {"x": 2.0, "y": 2.0},
        "initial": {"theta_deg": [80.0, -30.0, -30.0, -30.0, -30.0, -30.0]},
        "gains": {"alpha": [100.0] * 6},
    }
    six = parse_scenario(document, tmp_path / "six.toml")
    data, recorder = _filmed(
        six, RenderOptions(fps=10.0, width=64, height=48, t_final=0.1, quiet=True)
    )
    lines = recorder.hud_lines(data)
    tau = np.abs(data.actuator_force)
    j = int(np.argmax(tau))
    assert len(tau) == 6 > MOTOR_ROWS
    assert [text for text, _ in lines[5:7]] == [
        f"tau{j + 1} {tau[j]:7.0f} N m",
        "max of 6; 0 at limit",
    ]
    assert lines[7][0] == "contacts 0" and len(lines) == 8 <= hud_rows(6)


def test_a_contact_reddens_the_visual_twin_of_any_link_and_an_obstacle_itself() -> None:
    """The collision geom of link k, hidden, is shown by linkK_visual, for any k (a link
    touching another link reddens both twins); a wall or the housing is itself."""
    ids = {"link3": 9, "link3_visual": 8, "link12": 40, "link12_visual": 39, "roof": 12}
    assert [shown_geom(ids, g) for g in ("link3", "link12", "roof")] == [8, 39, 12]
