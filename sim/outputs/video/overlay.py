"""What is painted over MuJoCo's render of each frame, and the painter that makes a frame.

The geoms in contact turn red in the scene itself, and the kinematic ghost, when there
is one, is drawn into it; the end-effector's trail, a ring around the target and a text
box (time, distance to the target, clearance, torques, contacts) are painted onto the
image: the camera's projection places them, pixel layers hold the trail and ring, and a
glyph atlas draws the text.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np
from numpy.typing import NDArray

from sim.choices import Array
from sim.outputs.video.ghost import Ghost
from sim.outputs.video.options import HUD_COLUMNS, Image, hud_font, hud_rows
from sim.outputs.video.scene import CAMERA, fixed_camera
from sim.scenario import Scenario

RGB = tuple[int, int, int]  # a colour, 0..255 per channel

CONTACT_RGBA = np.array([0.95, 0.1, 0.1, 1.0], np.float32)
TRAIL_RGB = (255, 165, 40)
TARGET_RGB = (70, 230, 100)
TEXT_RGB = (240, 240, 240)
MUTED_RGB = (170, 170, 170)
ALERT_RGB = (255, 70, 60)


class Projection:
    """World points to pixel coordinates of the fixed camera (pinhole, fovy vertical)."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int) -> None:
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)  # the camera is fixed: any pose places it
        mujoco.mj_camlight(model, data)
        cam = model.camera(CAMERA).id
        self.camera_id = cam
        self.pos = data.cam_xpos[cam].copy()
        self.rot = data.cam_xmat[cam].reshape(3, 3).copy()
        self._focal = 0.5 * height / math.tan(math.radians(model.cam_fovy[cam]) / 2)
        self._centre = np.array((width / 2, height / 2))

    def pixels(self, points: Array) -> Array:
        """Pixel coordinates (n, 2) of world points (n, 3): x right, y down [px]."""
        local = (points - self.pos) @ self.rot  # rows of R^T (p - pos): camera frame
        depth = -local[:, 2]  # the camera looks along its -z
        return (
            self._centre + self._focal * np.stack((local[:, 0], -local[:, 1]), 1) / depth[:, None]
        )

    def metres_per_pixel(self, point: Array) -> float:
        """Size of one pixel at a world point [m]."""
        return float(-((point - self.pos) @ self.rot)[2] / self._focal)


class Layer:
    """Pixels painted in one colour on every frame (a trail, a marker), kept as indices.

    Lines are drawn once, as they grow; painting a frame is one fancy-indexed store, so
    a long trail costs no more per frame than the pixels it covers.
    """

    def __init__(self, width: int, height: int, radius: float, rgb: RGB) -> None:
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

    def polyline(self, points: Array) -> None:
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


class TextBox:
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

        px, self.cell, self.pad = hud_font(height)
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

    def draw(self, image: Image, lines: Sequence[tuple[str, RGB]]) -> None:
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


class Painter:
    """A frame of the run: MuJoCo's render, contact highlight, target, trail and text."""

    def __init__(
        self, renderer: mujoco.Renderer, scenario: Scenario, ghost: Ghost | None = None
    ) -> None:
        """A painter of `renderer`'s frames of `scenario`, with the kinematic `ghost`."""
        model = renderer.model
        self.ghost = ghost
        self.renderer = renderer
        self.camera = fixed_camera(model)
        width, height = renderer.width, renderer.height
        self.image = np.empty((height, width, 3), np.uint8)
        self.projection = Projection(model, width, height)
        target = np.array((scenario.target.x, scenario.target.y, 0.0))
        self.trail = Layer(width, height, max(1.0, height / 400), TRAIL_RGB)
        self.marker = Layer(width, height, max(0.7, height / 600), TARGET_RGB)
        ring = max(4.0, height / 45)  # [px]
        angle = np.linspace(0, 2 * np.pi, 65)
        centre = self.projection.pixels(target[None])[0]
        self.marker.polyline(centre + ring * np.stack((np.cos(angle), np.sin(angle)), 1))
        self.text = TextBox(height, rows=hud_rows(scenario.geometry.joints), columns=HUD_COLUMNS)
        self.geom_ids = {model.geom(i).name: i for i in range(model.ngeom)}

    def frame(
        self,
        data: mujoco.MjData,
        touching: set[int],
        lines: list[tuple[str, RGB]],
    ) -> Image:
        """Render `data`, geoms `touching` in red, the ghost at `data.time`; the image is
        reused by the next frame."""
        self._scene(data)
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

    def geoms_seen(self, data: mujoco.MjData) -> NDArray[np.int32]:
        """The model geom drawn at each pixel of `data`'s frame (height, width), -1 where
        none is (the sky, or a ghost's user geom): what a frame shows, for its checks."""
        self._scene(data)
        self.renderer.enable_segmentation_rendering()
        try:
            seen = self.renderer.render()
        finally:
            self.renderer.disable_segmentation_rendering()
        return np.where(seen[..., 1] == mujoco.mjtObj.mjOBJ_GEOM, seen[..., 0], -1)

    def _scene(self, data: mujoco.MjData) -> None:
        """MuJoCo's scene of `data` from the display camera, with the ghost."""
        # The physics' MjData carries the camera pose of the physics' model; the display
        # model's framing (`render_model`) replaces it here, before the scene is made.
        cam = self.projection.camera_id
        data.cam_xpos[cam] = self.projection.pos
        data.cam_xmat[cam] = self.projection.rot.reshape(-1)
        self.renderer.update_scene(data, camera=self.camera)
        if self.ghost is not None:
            self.ghost.draw(self.renderer.scene, data.time)
