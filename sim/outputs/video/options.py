"""How a run is rendered: a video's options and their limits, its frames and their count."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import NDArray

from sim.errors import OptionError
from sim.value_checks import is_positive, require_positive

if TYPE_CHECKING:
    from sim.scenario import Scenario

Image = NDArray[np.uint8]  # a frame: (height, width, 3), RGB

MAX_FPS = 240.0
# [1/s]: a frame every 10 s is a slide show already; at 1e-300 fps ffmpeg was seen to fail.
MIN_FPS = 0.1
MIN_SIDE = 16  # [px]; smaller frames are of no use and trouble some H.264 encoders
HUD_COLUMNS = 22  # "tau1  1234/5000 N m", "clearance, lyapunov"; longer lines are cut
# A line per motor up to this many; more would crowd the frame, so the torques of a
# longer arm are two lines: the motor nearest its limit, and how many are at theirs.
MOTOR_ROWS = 5
Camera = Literal["top", "perspective"]
CAMERAS: tuple[Camera, ...] = ("top", "perspective")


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
        camera: "top" (looking down at the plane of motion) or "perspective".
        ghost: Draw the kinematic model's arm, translucent, beside the physics arm.
        torque_limit: Saturation of the motors [N m]: one for all, or one per joint; or
            None.

    Raises:
        OptionError: An option is outside what is allowed (one line naming it).
    """

    fps: float = 30.0
    width: int = 640
    height: int = 480
    speed: float = 1.0
    t_final: float | None = None
    quiet: bool = False
    camera: Camera = "top"
    ghost: bool = False
    torque_limit: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if self.camera not in CAMERAS:
            raise OptionError(f"camera must be one of {', '.join(CAMERAS)}, got {self.camera!r}")
        if not is_positive(self.fps) or not MIN_FPS <= self.fps <= MAX_FPS:
            raise OptionError(
                f"fps must be a number > 0, from {MIN_FPS:g} to {MAX_FPS:g}, got {self.fps!r}"
            )
        for name in ("width", "height"):
            value = getattr(self, name)
            # Only the type here: a size too small gets its own message below.
            if isinstance(value, bool) or not isinstance(value, int):
                raise OptionError(f"size: {name} must be a whole number of pixels, got {value!r}")
        size = f"{self.width}x{self.height}"
        if min(self.width, self.height) < MIN_SIDE:
            raise OptionError(f"size {size}: width and height must be at least {MIN_SIDE} px")
        if self.width % 2 or self.height % 2:
            raise OptionError(
                f"size {size}: width and height must be even (H.264 with yuv420p needs it)"
            )
        require_positive("speed", self.speed, OptionError)
        if self.t_final is not None and not is_positive(self.t_final):
            raise OptionError(f"t_final must be a finite number > 0 [s], got {self.t_final!r}")

    def end_of(self, scenario: Scenario) -> float:
        """Where a run of `scenario` rendered with these options ends [s]: `t_final`, else
        the scenario's."""
        return scenario.t_final if self.t_final is None else self.t_final


def hud_font(height: int) -> tuple[int, tuple[int, int], int]:
    """The text box's font size, cell (height, width) and padding [px] in frames of
    `height` [px]: the font scales with the frame."""
    px = max(8, round(height / 36))
    return px, (math.ceil(1.3 * px), math.ceil(0.62 * px)), max(2, px // 3)


def hud_rows(joints: int) -> int:
    """Lines of the text box of an arm of `joints` motors: the title (two lines), time,
    distance, clearance, the torques (`MOTOR_ROWS`) and the contact (two lines)."""
    return 7 + (joints if joints <= MOTOR_ROWS else 2)


def hud_width(height: int) -> int:
    """Width of the text box of `HUD_COLUMNS` characters in frames of `height` [px]."""
    _, cell, pad = hud_font(height)
    return HUD_COLUMNS * cell[1] + 2 * pad


def frame_count(t_end: float, fps: float, speed: float, dt: float) -> int:
    """Frames i >= 0 with i * speed / fps within half a step of a run ending at t_end [s]."""
    return math.floor((t_end + dt / 2) * fps / speed) + 1
