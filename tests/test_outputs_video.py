"""Headless MP4 renders: frames, timing, contact highlight, bad options, atomic output."""

from __future__ import annotations

import itertools
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import imageio_ffmpeg
import mediapy
import mujoco
import numpy as np
import pytest

import sim.outputs.video
import sim.outputs.video.overlay
from benchmarks.render import bench_render
from sim import Scenario, SimError
from sim.cli import main
from sim.outputs.video import RenderOptions, frame_count, render_scenario

ROOT = Path(__file__).resolve().parent.parent
# Scenario 2's paper variant touches the left wall with link 1 between t = 1.18 and 1.52 s.
SHORT = RenderOptions(fps=10.0, width=160, height=120, speed=2.0, t_final=1.4, quiet=True)


def read_video(path: Path) -> Any:
    sim.outputs.video.use_project_ffmpeg()
    return mediapy.read_video(path)


def red_pixels(image: np.ndarray) -> int:
    r, g, b = (image[..., i].astype(int) for i in range(3))
    return int(np.count_nonzero((r > 150) & (r > g + 80) & (r > b + 80)))


@pytest.fixture(scope="module")
def short_render(
    scenario2: Scenario, tmp_path_factory: pytest.TempPathFactory
) -> tuple[dict[str, Any], Any]:
    folder = tmp_path_factory.mktemp("render")
    summary = render_scenario(scenario2, folder / "short.mp4", SHORT, {1.2: folder / "still.png"})
    return summary, read_video(folder / "short.mp4")


def test_frames_are_taken_every_speed_over_fps_seconds_of_simulated_time() -> None:
    """Frame i shows t = i * speed / fps; the last one is within half a step of the end."""
    assert frame_count(1.4, fps=10, speed=2, dt=1e-3) == 8  # t = 0, 0.2, ..., 1.4
    assert frame_count(0.5, fps=30, speed=1, dt=1e-3) == 16
    assert frame_count(0.498, fps=30, speed=1, dt=1e-3) == 15
    assert frame_count(2.0, fps=24, speed=0.5, dt=1e-3) == 97


def test_a_short_render_decodes_with_the_expected_frames_size_and_rate(
    short_render: tuple[dict[str, Any], Any],
) -> None:
    """mediapy reads back one frame per 0.2 s of simulated time, 160x120, at 10 fps."""
    summary, video = short_render
    assert summary.frames == 8
    assert summary.t_simulated == pytest.approx(1.4)
    assert summary.stop is None
    assert video.shape == (8, 120, 160, 3)
    assert video.metadata.fps == pytest.approx(10.0)


def test_frames_are_not_blank_and_change_as_the_arm_moves(
    short_render: tuple[dict[str, Any], Any],
) -> None:
    """Every frame has structure; consecutive frames differ while the arm swings up."""
    _, video = short_render
    frames = video.astype(float)
    assert all(frame.std() > 10 for frame in frames)
    changes = [np.abs(b - a).mean() for a, b in itertools.pairwise(frames)]
    assert min(changes[:5]) > 0.3


def test_a_contact_turns_the_touching_geoms_red(
    short_render: tuple[dict[str, Any], Any],
) -> None:
    """The frames at t = 1.2 and 1.4 s show link 1 on the left wall, both red."""
    summary, video = short_render
    assert summary.contact_count > 0
    assert summary.contact_frames == 2
    quiet = max(red_pixels(frame) for frame in video[:6])
    for frame in video[6:]:
        assert red_pixels(frame) > quiet + 50


def test_the_overlay_text_changes_with_time(
    short_render: tuple[dict[str, Any], Any],
) -> None:
    """The top-left text box has bright text, and it differs from frame to frame (the
    time and distance lines, below the two title lines)."""
    _, video = short_render
    box = video[:, :48, :70].astype(float)
    assert all(np.count_nonzero(b.mean(axis=2) > 150) > 30 for b in box)
    assert np.abs(box[1] - box[0]).mean() > 1.0


def test_a_still_is_the_frame_of_its_time_without_the_video_losses(
    short_render: tuple[dict[str, Any], Any],
) -> None:
    """The PNG asked for at t = 1.2 s is frame 6, as sent to the encoder: on the pixels
    the motion changes, it is nearer frame 6 than any other, by a clear margin."""
    summary, video = short_render
    still = mediapy.read_image(Path(summary.path).with_name("still.png"))
    assert still.shape == (120, 160, 3)
    frames = video.astype(float)
    moving = frames.std(axis=0).max(axis=2) > 20  # the static floor only carries codec noise
    errors = [np.abs(still.astype(float) - frame)[moving].mean() for frame in frames]
    assert int(np.argmin(errors)) == 6
    assert errors[6] < 0.85 * sorted(errors)[1]


def test_the_package_selects_egl_and_ffmpeg_itself(tmp_path: Path) -> None:
    """With MUJOCO_GL unset and no ffmpeg on PATH, a render works: EGL, imageio's ffmpeg."""
    out = tmp_path / "bare.mp4"
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    env["PATH"] = str(tmp_path)  # nothing there: an ffmpeg on PATH cannot be used
    argv = ["render", "scenario1", "--size", "32x24", "--fps", "5", "--t-final", "0.2"]
    code = (
        "import os, sys\n"
        "from sim.cli import main\n"
        f"code = main({[*argv, '--quiet', '--out', str(out)]!r})\n"
        "print(os.environ['MUJOCO_GL'])\n"
        "sys.exit(code)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[-1] == "egl"
    assert read_video(out).shape == (2, 24, 32, 3)
    assert Path(sim.outputs.video.use_project_ffmpeg()) == Path(imageio_ffmpeg.get_ffmpeg_exe())


BAD_OPTIONS = {
    "odd size": (["--size", "65x48"], "even"),
    "zero size": (["--size", "0x48"], "at least 16"),
    "size beyond the offscreen buffer": (["--size", "4000x3000"], "offscreen buffer 1920x1080"),
    "garbage size": (["--size", "big"], "WIDTHxHEIGHT"),
    "zero fps": (["--fps", "0"], "fps must be"),
    "nan fps": (["--fps", "nan"], "fps must be"),
    "garbage fps": (["--fps", "ten"], "--fps"),
    "zero speed": (["--speed", "0"], "speed must be"),
    "negative t-final": (["--t-final", "-1"], "t_final must be"),
    "missing folder": (["--out", "no/such/folder/x.mp4"], "does not exist"),
    "a folder": (["--out", "."], "is a directory"),
    "not an mp4": (["--out", "x.avi"], ".mp4"),
}


@pytest.mark.parametrize("argv, expected", BAD_OPTIONS.values(), ids=BAD_OPTIONS.keys())
def test_a_bad_option_is_one_line_and_exit_code_2(
    argv: list[str],
    expected: str,
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Size, fps, speed, end time or output outside what is allowed: one line, code 2."""
    monkeypatch.chdir(tmp_path)
    assert main(["render", "scenario2", "--quiet", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert expected in err
    assert list(tmp_path.iterdir()) == []


def test_no_egl_is_one_line_that_suggests_osmesa(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A GL context that cannot be made gives exit 2 and a hint, not a traceback."""

    def no_display(*args: Any, **kwargs: Any) -> None:
        raise ImportError("Cannot initialize a EGL device display. This likely means ...")

    monkeypatch.setenv("MUJOCO_GL", "egl")
    monkeypatch.setattr(mujoco, "Renderer", no_display)
    out = tmp_path / "x.mp4"
    assert main(["render", "scenario2", "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "cannot create an EGL context" in err and "MUJOCO_GL=osmesa" in err
    assert list(tmp_path.iterdir()) == []


def test_an_interrupted_render_leaves_the_previous_file_and_no_part(
    scenario2: Scenario, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Ctrl-C in the middle: the old MP4 is untouched and no temporary file is left."""
    out = tmp_path / "scenario2-paper-lyapunov-demo.mp4"
    out.write_bytes(b"previous render")
    frame = sim.outputs.video.overlay.Painter.frame
    taken = []

    def interrupted(self: Any, *args: Any) -> Any:
        taken.append(1)
        if len(taken) == 3:
            raise KeyboardInterrupt
        return frame(self, *args)

    monkeypatch.setattr(sim.outputs.video.overlay.Painter, "frame", interrupted)
    with pytest.raises(KeyboardInterrupt):
        render_scenario(scenario2, out, SHORT)
    assert out.read_bytes() == b"previous render"
    assert [p.name for p in tmp_path.iterdir()] == ["scenario2-paper-lyapunov-demo.mp4"]


def test_an_encoder_that_fails_is_one_line_and_leaves_no_file(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """ffmpeg dying mid-render (a full disk, a kill) gives exit 2 and one line."""

    def broken_pipe(self: Any, image: Any) -> None:
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(mediapy.VideoWriter, "add_image", broken_pipe)
    argv = ["render", "scenario2", "--quiet", "--size", "32x24", "--t-final", "0.3"]
    assert main([*argv, "--out", str(tmp_path / "x.mp4")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "ffmpeg stopped taking frames" in err, err
    assert list(tmp_path.iterdir()) == []


def test_the_benchmark_reports_both_rates_in_the_same_units(scenario2: Scenario) -> None:
    """bench_render gives finite, positive frame rates and their ratio for a few frames."""
    result = bench_render(scenario2, frames=3, width=32, height=24)
    assert result.frames == 3
    for key in ("bare_fps", "pipeline_fps", "ratio", "with_physics_fps", "with_physics_ratio"):
        assert math.isfinite(getattr(result, key)) and getattr(result, key) > 0


def test_render_options_name_the_option_that_is_wrong() -> None:
    """The API raises SimError with the option's name, as the CLI reports it."""
    for kwargs, name in (
        ({"width": 64, "height": 47}, "size"),
        ({"fps": -1.0}, "fps"),
        ({"speed": math.inf}, "speed"),
        ({"t_final": 0.0}, "t_final"),
        ({"width": 64.0}, "width"),
    ):
        with pytest.raises(SimError, match=name):
            RenderOptions(**kwargs)


def test_the_readme_shows_the_committed_previews_as_stated() -> None:
    """Each scenario's preview holds the committed video's first 12 s (all of a shorter
    one) at 10 fps, 320x240, within 2 MiB, and the README shows it and links its MP4."""
    from PIL import Image

    from sim.folders import ROOT
    from sim.outputs.video.preview import (
        MAX_PREVIEW_BYTES,
        PREVIEW_FPS,
        PREVIEW_SECONDS,
        PREVIEW_WIDTH,
    )

    sim.outputs.video.use_project_ffmpeg()
    readme = (ROOT / "README.md").read_text()
    for scenario in ("scenario1", "scenario2"):
        name = f"{scenario}-paper-lyapunov-demo"
        path = ROOT / "renders" / f"{name}-preview.gif"
        with mediapy.VideoReader(ROOT / "renders" / f"{name}.mp4") as video:
            frames, fps = video.num_images, video.metadata.fps
        seconds = min(PREVIEW_SECONDS, frames / fps)
        with Image.open(path) as gif:
            assert abs(gif.n_frames - seconds * PREVIEW_FPS) <= 1
            assert gif.size == (PREVIEW_WIDTH, 240)
            assert gif.info["loop"] == 0
        assert 0 < path.stat().st_size <= MAX_PREVIEW_BYTES
        assert f"](renders/{name}-preview.gif)" in readme and f"(renders/{name}.mp4)" in readme


def test_a_preview_too_large_is_refused_and_not_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Above the size a README can carry: OutputError naming the size, no file left."""
    from sim.errors import OutputError
    from sim.folders import ROOT
    from sim.outputs.video import preview

    monkeypatch.setattr(preview, "MAX_PREVIEW_BYTES", 1000)
    out = tmp_path / "p.gif"
    with pytest.raises(OutputError, match="allowed: 1000"):
        video = ROOT / "renders" / "scenario1-paper-lyapunov-demo.mp4"
        preview.write_preview(video, out, seconds=1.0)
    assert list(tmp_path.iterdir()) == []
