"""Headless MP4 renders of dynamic runs: `python -m sim render SCENARIO`.

The physics is `sim.physics.loop.simulate_dynamic`; this module only watches it through the
observer hook. Whenever simulated time crosses the next frame time i * speed / fps, the
observer renders the scene from the fixed camera `workspace` (offscreen, through EGL,
which `sim/__init__.py` selects before mujoco is imported), turns the geoms in contact
red, paints the end-effector's trail, a ring around the target and a text box (time,
distance to the target, contacts) onto the image, and pipes it to ffmpeg (H.264,
yuv420p). The ffmpeg program is the one the `imageio-ffmpeg` wheel ships.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import math
import os
import queue
import re
import tempfile
import threading
import time
import warnings
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import imageio_ffmpeg
import mujoco
import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from sim.cli.args import add_scenario, scenario_of
from sim.common import RENDERS
from sim.errors import SimError
from sim.outputs.report import atomic_path, check_writable
from sim.physics.arm import END_EFFECTOR_SITE, TARGET_SITE
from sim.physics.loop import DynamicOptions, simulate_dynamic
from sim.physics.scene import build_model
from sim.scenario import Scenario
from sim.trajectory import Contact

if TYPE_CHECKING:  # mediapy imports matplotlib.pyplot: 0.4 s the CLI's other commands spare
    import mediapy

Image = NDArray[np.uint8]

CAMERA = "workspace"
MAX_FPS = 240.0
MIN_SIDE = 16  # [px]; smaller frames are of no use and trouble some H.264 encoders
# Visual geom that shows each collision geom (the collision geoms are in a hidden group).
VISUAL_OF = {"link1": "link1_visual", "link2": "link2_visual"}
CONTACT_RGBA = np.array([0.95, 0.1, 0.1, 1.0], np.float32)
TRAIL_RGB = (255, 165, 40)
TARGET_RGB = (70, 230, 100)
TEXT_RGB = (240, 240, 240)
MUTED_RGB = (170, 170, 170)
ALERT_RGB = (255, 70, 60)
CRF = 23  # x264's default quality; the scenes are flat and compress well
# veryfast: about 30 % less encoding CPU than x264's default preset (medium) here, for files
# as small (flat scenes); +faststart: the index up front, so that players start at once.
X264_ARGS = ("-preset", "veryfast", "-movflags", "+faststart")


@dataclass(frozen=True)
class RenderOptions:
    """How a run is rendered.

    Attributes:
        fps: Frame rate of the video [1/s].
        width: Frame width [px], even.
        height: Frame height [px], even.
        speed: Simulated seconds per video second.
        t_final: End of the run [s]; the scenario's when None.
        quiet: No progress bar.

    Raises:
        SimError: An option is outside what is allowed (one line naming it).
    """

    fps: float = 30.0
    width: int = 640
    height: int = 480
    speed: float = 1.0
    t_final: float | None = None
    quiet: bool = False

    def __post_init__(self) -> None:
        if not _is_number(self.fps) or not 0 < self.fps <= MAX_FPS:
            raise SimError(f"fps must be a number > 0 and <= {MAX_FPS:g}, got {self.fps!r}")
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int):
                raise SimError(f"size: {name} must be a whole number of pixels, got {value!r}")
        size = f"{self.width}x{self.height}"
        if min(self.width, self.height) < MIN_SIDE:
            raise SimError(f"size {size}: width and height must be at least {MIN_SIDE} px")
        if self.width % 2 or self.height % 2:
            raise SimError(
                f"size {size}: width and height must be even (H.264 with yuv420p needs it)"
            )
        if not _is_number(self.speed) or not self.speed > 0:
            raise SimError(f"speed must be a finite number > 0, got {self.speed!r}")
        if self.t_final is not None and not (_is_number(self.t_final) and self.t_final > 0):
            raise SimError(f"t_final must be a finite number > 0 [s], got {self.t_final!r}")


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def frame_count(t_end: float, fps: float, speed: float, dt: float) -> int:
    """Frames i >= 0 with i * speed / fps within half a step of a run ending at t_end [s]."""
    return math.floor((t_end + dt / 2) * fps / speed) + 1


def use_project_ffmpeg() -> str:
    """Point mediapy at the ffmpeg of the `imageio-ffmpeg` wheel; returns its path."""
    import mediapy

    try:
        path = imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError as err:
        raise SimError(f"no ffmpeg program from imageio-ffmpeg: {_first_line(err)}") from None
    mediapy.set_ffmpeg(path)
    _rename_vsync()
    return path


# ffmpeg's values of the removed global -vsync under its successor, the output option
# -fps_mode (ffmpeg >= 5.1), which takes no numbers.
_FPS_MODE = {"-1": "auto", "0": "passthrough", "1": "cfr", "2": "vfr"}


def _rename_vsync() -> None:
    """Let mediapy read videos with the ffmpeg that imageio-ffmpeg ships.

    mediapy <= 1.2.7 reads with `-vsync`, which ffmpeg 9 (in imageio-ffmpeg 0.8) removed,
    so `mediapy.read_video` fails with "Unrecognized option 'vsync'" (google/mediapy#88,
    open). Its ffmpeg calls go through `mediapy._run_ffmpeg`; this wraps it once to pass
    `-fps_mode` instead, and does nothing on a mediapy without that function.
    """
    import mediapy

    run = getattr(mediapy, "_run_ffmpeg", None)
    if run is None or getattr(run, "renames_vsync", False):
        return

    def run_ffmpeg(ffmpeg_args: Sequence[str], *args: Any, **kwargs: Any) -> Any:
        renamed = list(ffmpeg_args)
        for i, arg in enumerate(renamed[:-1]):
            if arg == "-vsync":
                renamed[i] = "-fps_mode"
                renamed[i + 1] = _FPS_MODE.get(renamed[i + 1], renamed[i + 1])
        return run(renamed, *args, **kwargs)

    setattr(run_ffmpeg, "renames_vsync", True)  # noqa: B010
    setattr(mediapy, "_run_ffmpeg", run_ffmpeg)  # noqa: B010


def render_model(scenario: Scenario, options: RenderOptions) -> mujoco.MjModel:
    """The scenario's scene compiled for display, checked against the requested size.

    It is the same scene the physics runs on (same geoms, bodies and sites, so the
    physics' MjData renders with it); only its lighting differs: toned down, so that the
    walls, lit straight from above and by the headlight, do not burn out to white, and
    without shadows, which nothing in this scene receives (there is no floor under the
    arm) but whose shadow-map pass made each frame take three times as long.
    """
    model = build_model(scenario)
    buffer = (model.vis.global_.offwidth, model.vis.global_.offheight)
    if options.width > buffer[0] or options.height > buffer[1]:
        raise SimError(
            f"size {options.width}x{options.height} exceeds the model's offscreen buffer "
            f"{buffer[0]}x{buffer[1]} (<visual><global offwidth offheight> in "
            f"{scenario.model_path.name})"
        )
    model.vis.headlight.ambient[:] = 0.3
    model.vis.headlight.diffuse[:] = 0.2
    model.vis.headlight.specular[:] = 0.0
    model.light_diffuse[:] *= 0.6
    model.light_specular[:] = 0.1
    model.light_castshadow[:] = 0
    return model


def open_renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    """An offscreen renderer; a backend that cannot start is a one-line SimError."""
    try:
        with warnings.catch_warnings():  # GLFW warns before failing: the error says it all
            warnings.simplefilter("ignore")
            return mujoco.Renderer(model, height=height, width=width)
    except Exception as err:  # the GL backends raise ImportError, RuntimeError, GLError...
        backend = os.environ.get("MUJOCO_GL", "")
        detail = _first_line(err)
        if backend.lower() == "egl":
            message = f"cannot create an EGL context for rendering ({detail}); "
            message += "try MUJOCO_GL=osmesa"
        else:
            message = (
                f"cannot create an OpenGL context for rendering with "
                f"MUJOCO_GL={backend or '(unset)'} ({detail}); try MUJOCO_GL=egl or osmesa"
            )
        raise SimError(message) from None


def _first_line(err: BaseException) -> str:
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__


class _Projection:
    """World points to pixel coordinates of the fixed camera (pinhole, fovy vertical)."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int) -> None:
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)  # the camera is fixed: any pose places it
        mujoco.mj_camlight(model, data)
        cam = model.camera(CAMERA).id
        self._pos = data.cam_xpos[cam].copy()
        self._rot = data.cam_xmat[cam].reshape(3, 3).copy()
        self._focal = 0.5 * height / math.tan(math.radians(model.cam_fovy[cam]) / 2)
        self._centre = np.array((width / 2, height / 2))

    def pixels(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Pixel coordinates (n, 2) of world points (n, 3): x right, y down [px]."""
        local = (points - self._pos) @ self._rot  # rows of R^T (p - pos): camera frame
        depth = -local[:, 2]  # the camera looks along its -z
        return (
            self._centre + self._focal * np.stack((local[:, 0], -local[:, 1]), 1) / depth[:, None]
        )

    def metres_per_pixel(self, point: NDArray[np.float64]) -> float:
        """Size of one pixel at a world point [m]."""
        return float(-((point - self._pos) @ self._rot)[2] / self._focal)


class _Layer:
    """Pixels painted in one colour on every frame (a trail, a marker), kept as indices.

    Lines are drawn once, as they grow; painting a frame is one fancy-indexed store, so
    a long trail costs no more per frame than the pixels it covers.
    """

    def __init__(self, width: int, height: int, radius: float, rgb: tuple[int, int, int]):
        """An empty layer.

        Args:
            width: Frame width [px].
            height: Frame height [px].
            radius: Half the line width [px].
            rgb: Colour, 0..255 per channel.
        """
        self._shape = (height, width)
        self._mask = np.zeros(width * height, bool)
        self._index = np.empty(0, np.intp)
        r = math.ceil(radius)
        dy, dx = np.mgrid[-r : r + 1, -r : r + 1]
        disk = dx**2 + dy**2 <= radius**2
        self._offsets = np.stack((dx[disk], dy[disk]), 1).astype(np.float64)
        self._rgb = np.array(rgb, np.uint8)

    def polyline(self, points: NDArray[np.float64]) -> None:
        """Draw segments through `points` (n, 2) [px], sampled every half pixel."""
        if len(points) == 0:
            return
        steps = np.diff(points, axis=0)
        counts = np.maximum(1, np.ceil(np.hypot(*steps.T) / 0.5)).astype(np.intp)
        starts = np.repeat(points[:-1], counts, axis=0)
        fraction = (np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)) / (
            np.repeat(counts, counts)
        )
        samples = np.concatenate(
            (starts + fraction[:, None] * np.repeat(steps, counts, 0), points[-1:])
        )
        spots = np.floor(samples[:, None, :] + self._offsets[None]).reshape(-1, 2).astype(np.intp)
        height, width = self._shape
        inside = (spots[:, 0] >= 0) & (spots[:, 0] < width) & (spots[:, 1] >= 0)
        inside &= spots[:, 1] < height
        index = np.unique(spots[inside, 1] * width + spots[inside, 0])
        new = index[~self._mask[index]]
        self._mask[new] = True
        self._index = np.concatenate((self._index, new))

    def paint(self, image: Image) -> None:
        """Paint the layer's pixels onto an image (height, width, 3)."""
        image.reshape(-1, 3)[self._index] = self._rgb


class _TextBox:
    """A few lines of text in a dark box in the top-left corner of every frame.

    matplotlib's Agg rasterises each printable ASCII character of a monospaced font once,
    into a cell; a frame's text is then a row of cells alpha-blended into the image, which
    costs microseconds where drawing text with matplotlib per frame would cost
    milliseconds. The box has a fixed size, so that it does not flicker as lines change.
    """

    def __init__(self, height: int, rows: int, columns: int) -> None:
        """Make the glyph atlas.

        Args:
            height: Frame height [px]; the font scales with it.
            rows: Lines of text the box holds.
            columns: Characters per line; longer lines are cut.
        """
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        px = max(8, round(height / 36))  # font size [px]
        self.cell = (math.ceil(1.3 * px), math.ceil(0.62 * px))  # (height, width) [px]
        self.pad = max(2, px // 3)  # [px]
        self.columns = columns
        self.box = (rows * self.cell[0] + 2 * self.pad, columns * self.cell[1] + 2 * self.pad)
        chars = [chr(c) for c in range(32, 127)]
        pitch = 2 * self.cell[1]  # room for a glyph overhanging its advance
        dpi = 100
        fig = Figure(figsize=(pitch * len(chars) / dpi, self.cell[0] / dpi), dpi=dpi)
        fig.patch.set_facecolor("black")
        for i, char in enumerate(chars):
            fig.text(
                (i * pitch + 0.5) / (pitch * len(chars)),
                0.3 * px / self.cell[0],  # the baseline, with room below for descenders
                char,
                color="white",
                fontsize=px * 72 / dpi,
                family="DejaVu Sans Mono",
                va="baseline",
            )
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        coverage = np.asarray(canvas.buffer_rgba())[: self.cell[0], :, 0].astype(np.float32)
        self._glyphs = {
            char: coverage[:, i * pitch : i * pitch + self.cell[1]] / 255
            for i, char in enumerate(chars)
        }

    def draw(self, image: Image, lines: Sequence[tuple[str, tuple[int, int, int]]]) -> None:
        """Blend `lines` (text, colour) into the box in the top-left corner of `image`."""
        box = image[: self.box[0], : self.box[1]]
        box //= 3  # darken what is behind the text so that it reads on any background
        blank = self._glyphs[" "]
        for k, (text, rgb) in enumerate(lines):
            if not text:
                continue
            top = self.pad + k * self.cell[0]
            cells = [self._glyphs.get(c, blank) for c in text[: self.columns]]
            alpha = np.concatenate(cells, axis=1)
            region = image[top : top + self.cell[0], self.pad : self.pad + alpha.shape[1]]
            a = alpha[: region.shape[0], : region.shape[1], None]
            region[:] = region + (np.array(rgb, np.float32) - region) * a


class _Painter:
    """A frame of the run: MuJoCo's render, contact highlight, target, trail and text."""

    def __init__(self, renderer: mujoco.Renderer, scenario: Scenario) -> None:
        model = renderer.model
        self.renderer = renderer
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self.camera.fixedcamid = model.camera(CAMERA).id
        width, height = renderer.width, renderer.height
        self.image = np.empty((height, width, 3), np.uint8)
        self.projection = _Projection(model, width, height)
        target = np.array((scenario.target.x, scenario.target.y, 0.0))
        self.trail = _Layer(width, height, max(1.0, height / 400), TRAIL_RGB)
        self.marker = _Layer(width, height, max(0.7, height / 600), TARGET_RGB)
        ring = max(4.0, height / 45)  # [px]
        angle = np.linspace(0, 2 * np.pi, 65)
        centre = self.projection.pixels(target[None])[0]
        self.marker.polyline(centre + ring * np.stack((np.cos(angle), np.sin(angle)), 1))
        self.text = _TextBox(height, rows=5, columns=18)
        self.geom_ids = {model.geom(i).name: i for i in range(model.ngeom)}

    def frame(
        self,
        data: mujoco.MjData,
        touching: set[int],
        lines: list[tuple[str, tuple[int, int, int]]],
    ) -> Image:
        """Render `data`, geoms `touching` in red; the image is reused by the next frame."""
        self.renderer.update_scene(data, camera=self.camera)
        if touching:
            scene = self.renderer.scene
            for i in range(scene.ngeom):
                geom = scene.geoms[i]
                if geom.objtype == mujoco.mjtObj.mjOBJ_GEOM and geom.objid in touching:
                    geom.rgba[:] = CONTACT_RGBA
        self.renderer.render(out=self.image)
        self.marker.paint(self.image)
        self.trail.paint(self.image)
        self.text.draw(self.image, lines)
        return self.image


class _Recorder:
    """The observer: collects the trail and contacts at every step, takes the frames."""

    def __init__(
        self,
        painter: _Painter,
        writer: _Feeder,
        scenario: Scenario,
        options: RenderOptions,
        n_frames: int,
        progress: tqdm[Any],
        snapshots: list[mujoco.MjData] | None,
        stills: dict[int, Path],
    ) -> None:
        self.painter = painter
        self.writer = writer
        self.options = options
        self.n_frames = n_frames
        self.progress = progress
        self.snapshots = snapshots
        self.stills = stills
        self.still_images: dict[Path, Image] = {}
        self.title = f"{scenario.name} {scenario.variant}"
        self.target = np.array((scenario.target.x, scenario.target.y))
        self.half_dt = scenario.dt / 2
        model = painter.renderer.model
        self.ee = model.site(END_EFFECTOR_SITE).id
        # A trail point per half pixel of motion: smooth curves, no needless points.
        target = model.site(TARGET_SITE).pos
        self.min_step = 0.5 * painter.projection.metres_per_pixel(np.array(target))
        self.pending: list[NDArray[np.float64]] = []
        self.last: NDArray[np.float64] | None = None
        self.touching: set[int] = set()
        self.touch_label = ("", "")  # (arm geom, obstacle geom) of the latest contact
        self.contact_count = 0
        self.contact_frames = 0
        self.frames = 0
        self.frame_s = 0.0  # wall-clock time spent taking frames, physics excluded [s]

    def __call__(
        self, model: mujoco.MjModel, data: mujoco.MjData, contacts: list[Contact]
    ) -> None:
        ee = data.site_xpos[self.ee]
        if self.last is None or math.dist(ee[:2], self.last[:2]) >= self.min_step:
            self.last = ee.copy()
            self.pending.append(self.last)
        if contacts:
            # Contacts between two frames show in the next one: none can go unseen.
            ids = self.painter.geom_ids
            for c in contacts:
                self.touching.update((ids[VISUAL_OF.get(c.geom1, c.geom1)], ids[c.geom2]))
            self.contact_count += len(contacts)
            self.touch_label = (contacts[-1].geom1, contacts[-1].geom2)
        while (
            self.frames < self.n_frames
            and data.time >= self.frames * self.options.speed / self.options.fps - self.half_dt
        ):
            self._take(data)

    def _take(self, data: mujoco.MjData) -> None:
        start = time.perf_counter()
        painter = self.painter
        if len(self.pending) > 1 or self.frames == 0:
            painter.trail.polyline(painter.projection.pixels(np.array(self.pending)))
            self.pending = self.pending[-1:]  # the next stretch starts where this one ends
        ee = data.site_xpos[self.ee]
        distance = math.hypot(ee[0] - self.target[0], ee[1] - self.target[1])
        speed = f" x{self.options.speed:g}" if self.options.speed != 1 else ""
        # Short lines: the box must not hide the walls at the sizes people render.
        lines = [
            (self.title, MUTED_RGB),
            (f"t = {data.time:.2f} s{speed}", TEXT_RGB),
            (f"to target {distance:.4f} m", TEXT_RGB),
        ]
        if self.touching:
            arm, obstacle = self.touch_label
            lines += [(f"CONTACT {arm}", ALERT_RGB), (obstacle, ALERT_RGB)]
        else:
            lines += [(f"contacts {self.contact_count}", TEXT_RGB)]
        image = painter.frame(data, self.touching, lines)
        self.writer.add_image(image)
        if self.touching:
            self.contact_frames += 1
            self.touching.clear()
        self.frame_s += time.perf_counter() - start
        if self.snapshots is not None:
            self.snapshots.append(copy.copy(data))
        if self.frames in self.stills:
            self.still_images[self.stills[self.frames]] = image.copy()
        self.frames += 1
        self.progress.update(1)


class _Feeder:
    """Hands frames to ffmpeg from a thread of its own.

    Writing a frame into ffmpeg's pipe waits on ffmpeg reading it; the write releases the
    GIL, so from a thread that wait overlaps the physics of the next frame.
    """

    def __init__(self, writer: mediapy.VideoWriter) -> None:
        self._writer = writer
        self._queue: queue.Queue[Image | None] = queue.Queue(maxsize=2)
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="ffmpeg-feeder", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while (image := self._queue.get()) is not None:
            if self._error is None:
                try:
                    self._writer.add_image(image)
                except BaseException as err:  # reported in the main thread
                    self._error = err

    def add_image(self, image: Image) -> None:
        """Queue a copy of `image` (the caller reuses its buffer)."""
        self._check()
        self._queue.put(image.copy())

    def close(self) -> None:
        """Wait until every queued frame is written (again: at once)."""
        if self._thread.is_alive():
            self._queue.put(None)
            self._thread.join()
        self._check()

    def _check(self) -> None:
        if self._error is not None:
            raise SimError(f"ffmpeg stopped taking frames: {_first_line(self._error)}")


@contextlib.contextmanager
def _encoder(path: Path, options: RenderOptions) -> Iterator[_Feeder]:
    """ffmpeg encoding H.264, yuv420p, at the video's frame rate, fed frame by frame."""
    import mediapy

    use_project_ffmpeg()
    writer = mediapy.VideoWriter(
        path,
        shape=(options.height, options.width),
        fps=options.fps,
        codec="h264",
        crf=CRF,
        encoded_format="yuv420p",
        ffmpeg_args=list(X264_ARGS),
    )
    try:
        writer.__enter__()
    except (OSError, RuntimeError) as err:
        raise SimError(f"cannot start ffmpeg: {_first_line(err)}") from None
    feeder = _Feeder(writer)
    try:
        yield feeder
        feeder.close()
    except BaseException:
        with contextlib.suppress(Exception):  # the error in flight is the one to report
            feeder.close()
        with contextlib.suppress(Exception):
            writer.close()
        raise
    try:
        writer.close()
    except (OSError, RuntimeError) as err:
        raise SimError(f"ffmpeg failed to write {path}: {_first_line(err)}") from None


def render_scenario(
    scenario: Scenario,
    out: Path,
    options: RenderOptions | None = None,
    stills: Mapping[float, Path] | None = None,
) -> dict[str, Any]:
    """Render a dynamic run of `scenario` to an MP4 file.

    Args:
        scenario: What to run (its avoidance variant included).
        out: The .mp4 path; written atomically (an interrupted render leaves none).
        options: Frame rate, size, speed, end time and progress bar.
        stills: PNG paths of frames to keep as images, by simulated time [s]; each gets
            the frame nearest that time, exactly as it went to the encoder.

    Returns:
        path, frames, size [px], fps [1/s], speed, t_simulated [s], contact_count (active
        contacts over all steps, as in the run report), contact_frames (frames showing a
        contact), stop (why the run ended early, or None), wall_s (wall-clock time of the
        whole loop, physics included) and frames_s (of taking the frames: rendering,
        painting, encoding, the encoder's flush) [s].

    Raises:
        SimError: Bad options or output path, no GL context, or ffmpeg failing.
    """
    return _render(scenario, Path(out), options or RenderOptions(), stills=stills)


def _render(
    scenario: Scenario,
    out: Path,
    options: RenderOptions,
    renderer: mujoco.Renderer | None = None,
    snapshots: list[mujoco.MjData] | None = None,
    stills: Mapping[float, Path] | None = None,
) -> dict[str, Any]:
    check_writable(out)
    if out.suffix.lower() != ".mp4":
        raise SimError(f"output {out} must end in .mp4")
    t_final = scenario.t_final if options.t_final is None else options.t_final
    # The trajectory is only summarised: sample it about every 0.01 s, on the step grid.
    dynamic = DynamicOptions(
        dt=scenario.dt, output_step=scenario.dt * max(1, round(0.01 / scenario.dt))
    )
    t_end = round(t_final / dynamic.dt) * dynamic.dt
    n_frames = frame_count(t_end, options.fps, options.speed, dynamic.dt)
    still_frames = {}
    for t, path in (stills or {}).items():
        path = Path(path)
        check_writable(path)
        if path.suffix.lower() != ".png" or not 0 <= t <= t_end:
            raise SimError(f"still {path} at t = {t} s: must be a .png within 0..{t_end:g} s")
        still_frames[min(n_frames - 1, round(t * options.fps / options.speed))] = path
    owned = renderer is None
    if renderer is None:
        renderer = open_renderer(render_model(scenario, options), options.width, options.height)
    try:
        painter = _Painter(renderer, scenario)
        bar = tqdm(total=n_frames, unit="frame", desc=scenario.name, disable=options.quiet)
        with bar, atomic_path(out) as tmp:
            with _encoder(tmp, options) as writer:
                recorder = _Recorder(
                    painter, writer, scenario, options, n_frames, bar, snapshots, still_frames
                )
                start = time.perf_counter()
                trajectory = simulate_dynamic(
                    scenario, scenario.controller(), t_final, dynamic, observer=recorder
                )
                flush = time.perf_counter()
            end = time.perf_counter()  # the encoder has finished the file
    finally:
        if owned:
            renderer.close()
    _write_stills(recorder.still_images)
    return {
        "path": str(out),
        "frames": recorder.frames,
        "size": [options.width, options.height],
        "fps": options.fps,
        "speed": options.speed,
        "t_simulated": float(trajectory.t[-1]),
        "contact_count": len(trajectory.contacts),
        "contact_frames": recorder.contact_frames,
        "stop": None if trajectory.stop is None else str(trajectory.stop),
        "wall_s": end - start,
        "frames_s": recorder.frame_s + end - flush,
    }


def _write_stills(images: dict[Path, Image]) -> None:
    import mediapy

    for path, image in images.items():
        with atomic_path(path) as tmp:
            mediapy.write_image(tmp, image)


def bench_render(
    scenario: Scenario, frames: int = 60, width: int = 640, height: int = 480, repeats: int = 3
) -> dict[str, Any]:
    """Frames per second of the render pipeline against bare renders of the same frames.

    The pipeline renders a run and keeps a copy of MjData at each frame (not timed); the
    bare pass renders those copies with `mujoco.Renderer` alone (update_scene and render
    into one preallocated image). Both use the same renderer, warmed up first, in this
    process, and alternate `repeats` times; the fastest pass of each kind counts, as
    other work on the machine only ever slows a pass down.

    Returns:
        frames, width, height; bare_fps, pipeline_fps [1/s] and ratio (pipeline time over
        bare time: render, trail, text and encoding, the target is at most 1.3); and
        with_physics_fps, with_physics_ratio, the same with the simulation between frames
        counted too (the wall-clock rate of `python -m sim render`).
    """
    fps = 30.0
    options = RenderOptions(
        fps=fps, width=width, height=height, t_final=(frames - 1) / fps, quiet=True
    )
    model = render_model(scenario, options)
    renderer = open_renderer(model, width, height)
    try:
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        camera.fixedcamid = model.camera(CAMERA).id
        image = np.empty((height, width, 3), np.uint8)
        warm = mujoco.MjData(model)
        mujoco.mj_forward(model, warm)
        for _ in range(3):  # the first renders compile shaders and fill caches
            renderer.update_scene(warm, camera=camera)
            renderer.render(out=image)
        pipeline, whole, bare = math.inf, math.inf, math.inf
        with tempfile.TemporaryDirectory() as folder:
            for _ in range(max(1, repeats)):
                snapshots: list[mujoco.MjData] = []
                out = Path(folder) / "bench.mp4"
                summary = _render(scenario, out, options, renderer, snapshots)
                pipeline = min(pipeline, summary["frames_s"])
                whole = min(whole, summary["wall_s"])
                start = time.perf_counter()
                for data in snapshots:
                    renderer.update_scene(data, camera=camera)
                    renderer.render(out=image)
                bare = min(bare, time.perf_counter() - start)
    finally:
        renderer.close()
    n = len(snapshots)
    return {
        "frames": n,
        "width": width,
        "height": height,
        "bare_fps": n / bare,
        "pipeline_fps": n / pipeline,
        "ratio": pipeline / bare,
        "with_physics_fps": n / whole,
        "with_physics_ratio": whole / bare,
    }


def _size(text: str) -> tuple[int, int]:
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
    p.add_argument("--out", type=Path, help="MP4 path (default renders/SCENARIO.mp4)")
    p.add_argument("--fps", type=float, default=30.0, help="video frame rate [1/s] (default 30)")
    p.add_argument(
        "--size",
        type=_size,
        default=(640, 480),
        metavar="WxH",
        help="frame size [px], both even (default 640x480)",
    )
    p.add_argument(
        "--speed", type=float, default=1.0, help="simulated seconds per video second (default 1)"
    )
    p.add_argument("--t-final", type=float, help="end time [s] (default: the scenario's)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def cmd_render(args: argparse.Namespace) -> int:
    """`python -m sim render`: 0 when the run reached t_final, 1 when it stopped early."""
    options = RenderOptions(
        fps=args.fps,
        width=args.size[0],
        height=args.size[1],
        speed=args.speed,
        t_final=args.t_final,
        quiet=args.quiet,
    )
    scenario = scenario_of(args)
    out = args.out
    if out is None:
        RENDERS.mkdir(exist_ok=True)
        out = RENDERS / f"{scenario.name}.mp4"
    summary = render_scenario(scenario, out, options)
    width, height = summary["size"]
    print(
        f"{out}: {summary['frames']} frames {width}x{height} at {summary['fps']:g} fps, "
        f"t = 0..{summary['t_simulated']:g} s simulated, contacts {summary['contact_count']} "
        f"(shown in {summary['contact_frames']} frames)"
    )
    if summary["stop"]:
        print(f"  STOPPED: {summary['stop']}")
    return 0 if summary["stop"] is None else 1
