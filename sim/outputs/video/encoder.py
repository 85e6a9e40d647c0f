"""The encoder: ffmpeg from the `imageio-ffmpeg` wheel, driven through mediapy.

It points mediapy at that ffmpeg (with a workaround for mediapy's use of the removed
`-vsync`), starts it encoding H.264 (yuv420p) at the video's frame rate, and feeds it
frames from a thread of its own, so that waiting on ffmpeg overlaps the physics.
"""

from __future__ import annotations

import contextlib
import queue
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import imageio_ffmpeg

from sim.errors import BackendError
from sim.outputs.video.options import Image, RenderOptions

if TYPE_CHECKING:  # mediapy imports matplotlib.pyplot: 0.4 s the CLI's other commands spare
    import mediapy

CRF = 23  # x264's default quality; the scenes are flat and compress well
# veryfast: about 30 % less encoding CPU than x264's default preset (medium) here, for files
# as small (flat scenes); +faststart: the index up front, so that players start at once.
X264_ARGS = ("-preset", "veryfast", "-movflags", "+faststart")
# ffmpeg's values of the removed global -vsync under its successor, the output option
# -fps_mode (ffmpeg >= 5.1), which takes no numbers.
_FPS_MODE = {"-1": "auto", "0": "passthrough", "1": "cfr", "2": "vfr"}


def first_line(err: BaseException) -> str:
    """The first line of an error's message, or its class name when it has none."""
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__


def use_project_ffmpeg() -> str:
    """Point mediapy at the ffmpeg of the `imageio-ffmpeg` wheel; returns its path."""
    import mediapy

    try:
        path = imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError as err:
        raise BackendError(f"no ffmpeg program from imageio-ffmpeg: {first_line(err)}") from None
    mediapy.set_ffmpeg(path)
    _rename_vsync()
    return path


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


class Feeder:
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
            raise BackendError(f"ffmpeg stopped taking frames: {first_line(self._error)}")


@contextlib.contextmanager
def encoder(path: Path, options: RenderOptions) -> Iterator[Feeder]:
    """ffmpeg encoding H.264, yuv420p, at the video's frame rate, fed frame by frame.

    Args:
        path: The file ffmpeg writes; its suffix picks the container.
        options: The frame rate [1/s] and size [px] of the video.

    Yields:
        The feeder to hand frames to; leaving the block waits for ffmpeg to finish.

    Raises:
        BackendError: ffmpeg cannot start, stops taking frames or fails to write `path`.
    """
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
        raise BackendError(f"cannot start ffmpeg: {first_line(err)}") from None
    feeder = Feeder(writer)
    try:
        yield feeder
        feeder.close()
    except BaseException:
        with contextlib.suppress(Exception):  # the error in flight is the one to report
            feeder.close()
        with contextlib.suppress(Exception):
            writer.close()
        # A close that failed (ffmpeg, ended by the group's Ctrl-C, closed its pipe) has
        # not waited for ffmpeg, which may still open `path` after the caller removed it:
        # ended here, it writes nothing more. mediapy keeps the process as `_proc`.
        process = getattr(writer, "_proc", None)
        if process is not None:
            process.kill()
            process.wait()
        raise
    try:
        writer.close()
    except (OSError, RuntimeError) as err:
        raise BackendError(f"ffmpeg failed to write {path}: {first_line(err)}") from None
