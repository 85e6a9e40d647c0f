"""Discs, fixed and moving, in every picture: video frames, previews, framing, figures.

A dynamic render's frames come from the physics' MjData, whose mocap bodies the loop
puts where each moving disc's path is at the step's time; these tests check that the
frames show them there, that the camera frames every disc's path with or without a
room, that a preview keeps a moving disc's colour, and that the paper-style figure of a
(kinematic) run draws each disc at its centre with its radius.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import replace
from pathlib import Path

import matplotlib.pyplot as plt
import mujoco
import numpy as np
import pytest
from matplotlib.patches import Circle
from PIL import Image

from controller import link_ends
from controller.obstacles import Disc
from controller.paths import Drift, Orbit
from helpers import three_links
from sim import Scenario
from sim.integrate.kinematic import simulate_kinematic
from sim.outputs.figure import arm_figure
from sim.outputs.video import RenderOptions
from sim.outputs.video.framing import obstacle_extent
from sim.outputs.video.options import Camera, hud_width
from sim.outputs.video.overlay import ALERT_RGB, Painter, Projection
from sim.outputs.video.preview import write_preview
from sim.outputs.video.render import render_run
from sim.outputs.video.scene import HUD_GAP, MAX_RESERVED, open_renderer, render_model
from sim.scenario import load_scenario

PILLAR = Disc.fixed("pillar", (1.6, 3.0), 0.25)
DRONE = Disc("drone", 0.2, Drift((0.5, 4.5), (0.15, -0.05)))
FILM = RenderOptions(fps=5.0, width=320, height=240, t_final=2.0, quiet=True)


def room_with_discs() -> Scenario:
    """Scenario 2's room with a pillar between start and target and a drifting drone."""
    return replace(load_scenario("scenario2"), obstacles=(PILLAR, DRONE))


Film = tuple[Scenario, Path, list[mujoco.MjData], Painter]


@pytest.fixture(scope="module")
def film(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Film]:
    """The room with discs rendered dynamically for 2 s at 5 fps, 320x240 (11 frames):
    the scenario, the MP4, the MjData each frame was rendered from, and a painter of the
    renderer that made them (for segmentation renders of those data)."""
    scenario = room_with_discs()
    out = tmp_path_factory.mktemp("discs") / "discs.mp4"
    model = render_model(scenario, FILM)
    renderer = open_renderer(model, FILM.width, FILM.height)
    try:
        snapshots: list[mujoco.MjData] = []
        render_run(scenario, out, FILM, renderer, snapshots)
        yield scenario, out, snapshots, Painter(renderer, scenario)
    finally:
        renderer.close()


def _centroid(seen: np.ndarray, geom: int) -> np.ndarray:
    """Mean pixel position (x, y) [px] of the pixels showing `geom`, at pixel centres."""
    rows, cols = np.nonzero(seen == geom)
    assert len(rows) > 0, "the geom is not in the frame"
    return np.array((cols.mean() + 0.5, rows.mean() + 0.5))


def test_each_frame_of_a_dynamic_render_has_the_moving_disc_where_its_path_is(
    film: Film,
) -> None:
    """In the MjData of every frame the drone's mocap body is at c(t) of its path at that
    frame's time, and its body (which MuJoCo drew) there too; the frames are i / 5 s."""
    scenario, _, snapshots, painter = film
    model = painter.renderer.model
    body = model.body(DRONE.name).id
    mocap = model.body_mocapid[body]
    assert len(snapshots) == 11
    for i, data in enumerate(snapshots):
        assert data.time == pytest.approx(i / FILM.fps, abs=scenario.dt / 2)
        expected = DRONE.path.position(data.time)
        assert np.allclose(data.mocap_pos[mocap, :2], expected, rtol=0, atol=1e-12)
        assert np.allclose(data.xpos[body, :2], expected, rtol=0, atol=1e-12)


def test_the_pixels_of_each_disc_are_centred_where_it_is_at_the_frames_time(film: Film) -> None:
    """Segmentation renders of the frames' data: the drone's pixels are centred within
    1 px of its path's c(t) projected by the camera, and so far from its start by the
    last frame (0.32 m, some 13 px) that a drone left at c(0) would fail; the pillar's
    are centred on its fixed centre."""
    _, _, snapshots, painter = film
    model = painter.renderer.model
    pixels = painter.projection.pixels
    drone, pillar = model.geom(DRONE.name).id, model.geom(PILLAR.name).id
    at = []
    for data in snapshots:
        seen = painter.geoms_seen(data)
        centre = np.append(DRONE.path.position(data.time), 0.0)
        at.append(_centroid(seen, drone))
        assert np.linalg.norm(at[-1] - pixels(centre[None])[0]) < 1.0
        fixed = np.array([[*PILLAR.path.position(0.0), 0.0]])
        assert np.linalg.norm(_centroid(seen, pillar) - pixels(fixed)[0]) < 1.0
    assert np.linalg.norm(at[-1] - at[0]) > 10.0


def test_a_preview_keeps_the_moving_discs_colour_rather_than_the_alert_red(
    film: Film, tmp_path: Path
) -> None:
    """The GIF preview of the render, at the video's rate and half its width: at the
    drone's centre in its last frame the colour is nearer the drone's in the video's own
    frame than the text box's alert red (which the median cut gave it before the
    palette kept a moving disc's colour)."""
    import mediapy

    import sim.outputs.video

    _, video, snapshots, painter = film
    preview = write_preview(video, tmp_path / "p.gif", width=160, fps=5)
    centre = np.append(DRONE.path.position(snapshots[-1].time), 0.0)
    x, y = painter.projection.pixels(centre[None])[0]
    sim.outputs.video.use_project_ffmpeg()
    frame = mediapy.read_video(video)[-1]
    disc = frame[int(y), int(x)].astype(int)
    with Image.open(preview.path) as gif:
        gif.seek(preview.frames - 1)
        shown = np.asarray(gif.convert("RGB"))[int(y / 2), int(x / 2)].astype(int)
    assert np.linalg.norm(shown - disc) < np.linalg.norm(shown - np.array(ALERT_RGB))
    assert np.linalg.norm(shown - disc) < 30


def open_space() -> Scenario:
    """The generated three-link arm without a room, with discs beyond its reach of 6 m:
    one fixed, one drifting, one on an orbit."""
    discs = (
        Disc.fixed("far", (8.0, 3.0), 0.3),
        Disc("drifter", 0.2, Drift((-7.0, -2.0), (0.5, 0.0))),
        Disc("circler", 0.25, Orbit((0.0, 8.0), 1.0, 3.0)),
    )
    return replace(three_links(room=False), obstacles=discs)


def room_with_a_leaving_drone() -> Scenario:
    """Scenario 2's room with a drone that drifts out through the right wall."""
    leaving = Disc("leaving", 0.2, Drift((2.8, 4.0), (0.5, 0.1)))
    return replace(load_scenario("scenario2"), obstacles=(PILLAR, leaving))


@pytest.mark.parametrize("make", [open_space, room_with_a_leaving_drone], ids=["open", "room"])
@pytest.mark.parametrize("camera", ["top", "perspective"])
def test_the_camera_frames_every_discs_whole_path_right_of_the_text_box(
    make: Callable[[], Scenario], camera: Camera
) -> None:
    """Over a 4 s render, 64 points of each disc's rim at each of 401 times project
    inside the frame and right of the text box's strip; for the open space the framed
    arm is only its start pose, so the discs alone must widen the frame."""
    scenario = make()
    options = replace(FILM, width=640, height=480, t_final=4.0, camera=camera)
    start = link_ends(scenario.geometry, np.array(scenario.theta0))
    model = render_model(scenario, options, start)
    projection = Projection(model, options.width, options.height)
    strip = min(MAX_RESERVED, (hud_width(options.height) + HUD_GAP) / options.width)
    angle = np.linspace(0.0, 2 * np.pi, 64, endpoint=False)
    rim = np.stack((np.cos(angle), np.sin(angle)), 1)
    for disc in scenario.obstacles:
        centres = disc.path.position(np.linspace(0.0, 4.0, 401))
        points = (centres[:, None, :] + disc.radius * rim[None]).reshape(-1, 2)
        px = projection.pixels(np.column_stack((points, np.zeros(len(points)))))
        assert np.all(px[:, 0] >= strip * options.width - 1), disc.name
        assert np.all(px[:, 0] <= options.width) and np.all(px[:, 1] >= 0), disc.name
        assert np.all(px[:, 1] <= options.height), disc.name


def test_a_discs_box_holds_it_at_every_time_and_is_exact_when_it_is_fixed() -> None:
    """A fast orbit (a turn a second for 10 s, sampled at most every half radius): the
    disc at 100 001 times lies in its box; a fixed disc's box is its own square."""
    fast = Disc("fast", 0.1, Orbit((1.0, 2.0), 0.5, 1.0, phase=0.3))
    box = obstacle_extent(fast, 10.0)
    centres = fast.path.position(np.linspace(0.0, 10.0, 100_001))
    assert np.all(centres[:, 0] - 0.1 >= box.x[0]) and np.all(centres[:, 0] + 0.1 <= box.x[1])
    assert np.all(centres[:, 1] - 0.1 >= box.y[0]) and np.all(centres[:, 1] + 0.1 <= box.y[1])
    assert box.x[1] - box.x[0] < 2 * (0.5 + 0.1) * 1.05  # not a loose bound either
    square = obstacle_extent(PILLAR, 40.0)
    assert square.x == pytest.approx((1.35, 1.85)) and square.y == pytest.approx((2.75, 3.25))


def _circles(fig: plt.Figure) -> list[Circle]:
    return [p for p in fig.axes[0].patches if isinstance(p, Circle)]


def test_the_figure_of_a_kinematic_run_draws_each_disc_with_its_radius_where_it_is() -> None:
    """A kinematic run of 3 s among the pillar and the drone: the pillar is one filled
    circle of 0.25 m at (1.6, 3.0); the drone a dashed circle of 0.2 m at c(0) and a
    filled one at c(3 s), with its path between them as a line through c(t)."""
    scenario = room_with_discs()
    tr = simulate_kinematic(scenario.control_law(), scenario.initial_state(fk_start=False), 3.0)
    fig = arm_figure(scenario, tr, "kinematic")
    try:
        circles = _circles(fig)
        path = [line.get_xydata() for line in fig.axes[0].lines if line.get_linestyle() == ":"]
    finally:
        plt.close(fig)
    drawn = sorted((c.radius, *c.center, c.get_fill(), c.get_linestyle()) for c in circles)
    start, end = DRONE.path.position(0.0), DRONE.path.position(tr.t[-1])
    assert drawn == sorted(
        [
            (0.25, 1.6, 3.0, True, "-"),
            (0.2, *start, False, "--"),
            (0.2, *end, True, "-"),
        ]
    )
    (line,) = path
    line = np.asarray(line)
    assert np.allclose(line[[0, -1]], [start, end], rtol=0, atol=1e-12)
    t = (line[:, 0] - start[0]) / 0.15  # the drone drifts at 0.15 m/s along x
    assert np.allclose(line, DRONE.path.position(t), rtol=0, atol=1e-12)
    steps = np.hypot(*np.diff(line, axis=0).T)  # at most half a radius: a smooth line
    assert np.all(np.diff(t) > 0) and np.max(steps) <= DRONE.radius / 2 + 1e-12


def test_the_figure_of_anopen_space_shows_every_disc_inside_its_axes() -> None:
    """Without walls the axes still hold every disc's whole rim at start and end: the
    limits come from the discs as much as from the arm."""
    scenario = open_space()
    tr = simulate_kinematic(scenario.control_law(), scenario.initial_state(fk_start=False), 2.0)
    fig = arm_figure(scenario, tr, "kinematic")
    try:
        ax = fig.axes[0]
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        circles = _circles(fig)
    finally:
        plt.close(fig)
    assert len(circles) == 1 + 2 * 2
    for c in circles:
        (cx, cy), r = c.center, c.radius
        assert x0 <= cx - r and cx + r <= x1 and y0 <= cy - r and cy + r <= y1
