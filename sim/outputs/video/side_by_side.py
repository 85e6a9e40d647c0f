"""Two runs in one video, side by side, with one clock: `render --compare A,B`.

Each panel is a run filmed as `render` films one (its own physics loop and observer,
HUD, trail, contacts and ghost), at half the frame's width, and frame i of both panels
shows the same simulated time i * speed / fps. The runs go one after the other: the left
run's frames wait in a raw file in a temporary folder, then the right run's observer
joins each of its frames to the left frame of the same index and hands the pair to the
encoder. A run that stops early holds its last frame, so that the video has the frame
count of the longer run. Without a rectangle both panels frame the reach of both arms.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from sim.errors import OptionError, OutputError
from sim.outputs.files import atomic_path
from sim.outputs.video.encoder import Feeder, encoder
from sim.outputs.video.options import Image, RenderOptions
from sim.outputs.video.render import Plan, VideoSummary, check_mp4, film, reach_of
from sim.scenario import Scenario


class _Stored:
    """The left panel's frames, appended to a raw file, read back by index."""

    def __init__(self, path: Path, height: int, width: int) -> None:
        self._path = path
        self._shape = (height, width, 3)
        self._file = path.open("wb")
        self.count = 0
        self._frames: np.memmap[Any, np.dtype[np.uint8]] | None = None

    def add_image(self, image: Image) -> None:
        """Append a frame."""
        self._file.write(np.ascontiguousarray(image).tobytes())
        self.count += 1

    def __getitem__(self, i: int) -> Image:
        """Frame i, or the last one past the end (a run that stopped holds its frame)."""
        if self._frames is None:
            self._file.close()
            shape = (self.count, *self._shape)
            self._frames = np.memmap(self._path, dtype=np.uint8, mode="r", shape=shape)
        return np.asarray(self._frames[min(i, self.count - 1)])


class _Joined:
    """The right panel's sink: each of its frames beside the left one of the same index."""

    def __init__(self, left: _Stored, writer: Feeder) -> None:
        self._left = left
        self._writer = writer
        self.count = 0
        self._last: Image | None = None

    def add_image(self, image: Image) -> None:
        """Join frame i of the right panel to frame i of the left one, to the encoder."""
        self._writer.add_image(np.concatenate((self._left[self.count], image), axis=1))
        # The painter's buffer, not a copy: after the run's last frame nothing redraws it.
        self._last = image
        self.count += 1

    def finish(self) -> None:
        """The left panel's remaining frames, beside the right panel's last."""
        assert self._last is not None  # every run has its frame at t = 0
        while self.count < self._left.count:
            self.add_image(self._last)


def render_side_by_side(
    panels: Sequence[Scenario], out: Path, options: RenderOptions
) -> SideBySideSummary:
    """Render two runs side by side into one MP4 (module docstring).

    Args:
        panels: The left and the right run.
        out: The .mp4 path, written atomically.
        options: The whole frame's size (width a multiple of 4: two even panels), rate,
            speed, camera, ghost and progress bar.

    Returns:
        The whole video, and each panel's summary as `render_scenario` gives it.

    Raises:
        OptionError: Not two panels, or a width that does not split into two even halves.
        OutputError: An output path that cannot be written, or of the wrong kind.
    """
    if len(panels) != 2:
        raise OptionError(f"a side-by-side video has two panels, got {len(panels)}")
    if options.width % 4:
        raise OptionError(
            f"size {options.width}x{options.height}: the width of a side-by-side video must "
            "be a multiple of 4 (two panels of even width)"
        )
    check_mp4(out)
    try:
        half = replace(options, width=options.width // 2)
    except OptionError as err:
        raise OptionError(
            f"size {options.width}x{options.height} side by side, panels of "
            f"{options.width // 2}x{options.height}: {err}"
        ) from None
    plans = [Plan.of(s, half) for s in panels]
    needed = plans[0].n_frames * half.width * half.height * 3
    free = shutil.disk_usage(tempfile.gettempdir()).free
    if needed > free:
        raise OutputError(
            f"the left panel's {plans[0].n_frames} raw frames need {needed / 1e9:.1f} GB in "
            f"{tempfile.gettempdir()}, which has {free / 1e9:.1f} GB free; allowed: a shorter "
            "run (--t-final), a lower --fps or a smaller --size"
        )
    reached = None
    if any(s.rectangle is None for s in panels):
        # The physics arms' reach: a ghost that strays beyond it may leave the frame.
        reached = np.concatenate(
            [reach_of(s, p, None) for s, p in zip(panels, plans, strict=True)]
        )
    with tempfile.TemporaryDirectory(prefix="side-by-side-") as folder:
        left = _Stored(Path(folder) / "left.rgb", half.height, half.width)
        first = film(panels[0], half, plans[0], left, reached=reached)
        with atomic_path(out) as tmp:
            with encoder(tmp, options) as writer:
                joined = _Joined(left, writer)
                second = film(panels[1], half, plans[1], joined, reached=reached)
                joined.finish()
                flush = time.perf_counter()
            flush_s = time.perf_counter() - flush
    panels_made = (first.summary(out, half, 0.0), second.summary(out, half, flush_s))
    return SideBySideSummary(out, joined.count, (options.width, options.height), panels_made)


@dataclass(frozen=True)
class SideBySideSummary:
    """A side-by-side video.

    Attributes:
        path: The MP4.
        frames: Frames written.
        size: The whole frame's (width, height) [px].
        panels: The left and the right run's summaries, each of its own half.
    """

    path: Path
    frames: int
    size: tuple[int, int]
    panels: tuple[VideoSummary, VideoSummary]
