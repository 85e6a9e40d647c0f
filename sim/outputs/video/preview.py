"""Animated previews for the README: a rendered MP4 as a small looping GIF.

The frames are the video's own (taken from the physics loop's observer at the video's
rate), every k-th of them at the preview's lower rate, resized, and written as a GIF by
Pillow (matplotlib's dependency), atomically. A GIF plays inline wherever a README is
shown; the full MP4 is linked beside it.

Every frame is mapped, without dithering, onto one palette of `PREVIEW_COLOURS` made
from a few frames spread over the preview and the overlay's colours (`KEPT_RGB`): the
still parts of the scene (the backdrop,
the walls) then keep the same palette index from frame to frame, which GIF's frame
differencing stores once, where dithering each frame on its own palette makes them
flicker and costs several times the bytes.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim.errors import OutputError
from sim.outputs.files import atomic_path
from sim.outputs.video.encoder import use_project_ffmpeg
from sim.outputs.video.overlay import ALERT_RGB, RGB, TARGET_RGB, TEXT_RGB, TRAIL_RGB

PREVIEW_WIDTH = 320  # [px]; the height keeps the video's aspect ratio
PREVIEW_FPS = 10  # [frames/s]
PREVIEW_SECONDS = 12.0  # [s] of the video (not of simulated time) a preview shows
MAX_PREVIEW_BYTES = 2 * 1024 * 1024  # what a README can carry per preview
PREVIEW_COLOURS = 96
PALETTE_FRAMES = 6  # frames, evenly spread, that the palette is made from
# Colours kept in every palette whatever the frames hold: small saturated areas (a
# contact, the target, the trail, the links, a moving obstacle) lose to the greys of the
# backdrop in the median cut, and a contact may fall between the frames the palette is
# made from. Without its own entry a moving obstacle took the alert red of the text box.
KEPT_RGB: tuple[RGB, ...] = (
    (235, 30, 30),  # a geom in contact (CONTACT_RGBA, lit)
    (237, 106, 92),  # a moving obstacle (sim.physics.scene.MOVING_RGBA, lit)
    ALERT_RGB,
    TARGET_RGB,
    (25, 160, 60),  # the target site, lit
    TRAIL_RGB,
    (40, 80, 190),  # the links' material, lit
    TEXT_RGB,
    (0, 0, 0),
)


@dataclass(frozen=True)
class PreviewSummary:
    """An animated preview.

    Attributes:
        path: The GIF.
        frames: Its frames.
        size: (width, height) [px].
        fps: Its frame rate [1/s].
        bytes: Its size on disk.
    """

    path: Path
    frames: int
    size: tuple[int, int]
    fps: int
    bytes: int


def write_preview(
    video: Path,
    out: Path,
    width: int = PREVIEW_WIDTH,
    fps: int = PREVIEW_FPS,
    seconds: float = PREVIEW_SECONDS,
) -> PreviewSummary:
    """The first `seconds` of `video` as a GIF at `fps` and `width`, looping.

    Returns:
        What was written.

    Raises:
        OutputError: The GIF would exceed `MAX_PREVIEW_BYTES` (nothing is written).
    """
    import mediapy
    from PIL import Image

    use_project_ffmpeg()
    frames = mediapy.read_video(video)
    if frames.metadata is None:
        raise OutputError(f"video {video} has no frame rate to take a preview at")
    source_fps = float(frames.metadata.fps)
    end = min(len(frames), round(seconds * source_fps))
    picks = np.arange(0, end, source_fps / fps).astype(int)
    height = round(width * frames.shape[1] / frames.shape[2])
    images = [
        Image.fromarray(frames[i]).resize((width, height), Image.Resampling.LANCZOS) for i in picks
    ]
    spread = np.linspace(0, len(images) - 1, min(PALETTE_FRAMES, len(images))).astype(int)
    mosaic = Image.fromarray(np.concatenate([np.asarray(images[i]) for i in spread]))
    found = mosaic.quantize(PREVIEW_COLOURS - len(KEPT_RGB), dither=Image.Dither.NONE)
    colours = np.asarray(found.getpalette() or [])[: 3 * (PREVIEW_COLOURS - len(KEPT_RGB))]
    palette = Image.new("P", (1, 1))
    palette.putpalette([*colours.tolist(), *(c for rgb in KEPT_RGB for c in rgb)])
    images = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    with atomic_path(out) as tmp:
        images[0].save(
            tmp,
            save_all=True,
            append_images=images[1:],
            duration=round(1000 / fps),
            loop=0,
            optimize=True,
        )
        size = tmp.stat().st_size
        if size > MAX_PREVIEW_BYTES:
            raise OutputError(f"preview {out} would be {size} bytes; allowed: {MAX_PREVIEW_BYTES}")
    return PreviewSummary(out, len(images), (width, height), fps, size)
