"""The window the live view draws in: MuJoCo's passive viewer, opened only where a
display can show it, and closed with its threads (`sim.outputs.viewer` drives it)."""

from __future__ import annotations

import contextlib
import os
import threading
import warnings
from typing import Any, Protocol

import mujoco

from sim.errors import BackendError

CLOSE_TIMEOUT = 5.0  # [s] to wait for each of the viewer's threads to end after close
DISPLAY_HINT = "allowed: run it on a desktop, or under a virtual X server (xvfb-run)"


class NoDisplay(BackendError):
    """No window can be opened: no display, or GLFW cannot use it."""


class Viewer(Protocol):
    """What the observer uses of `mujoco.viewer.Handle` (a test passes a fake)."""

    @property
    def user_scn(self) -> mujoco.MjvScene: ...
    @property
    def cam(self) -> mujoco.MjvCamera: ...
    @property
    def opt(self) -> mujoco.MjvOption: ...
    def lock(self) -> contextlib.AbstractContextManager[Any]: ...
    def is_running(self) -> bool: ...
    def sync(self) -> None: ...
    def close(self) -> None: ...


def check_display() -> None:
    """Make sure GLFW can open a window here, before the viewer tries.

    `mujoco.viewer.launch_passive` opens its window on a thread of its own and waits for
    it without a timeout: a failure there leaves the caller waiting for ever, so the
    failure must be found here, where it can be one line. The probe is a hidden window,
    opened and closed again. GLFW stays initialised after a probe that succeeds (the
    viewer's own `glfw.init` is then a no-op): closing its connection to the X server
    would make an Xvfb that has no other client reset itself, and the viewer's
    connection, a moment later, would fail.

    Raises:
        NoDisplay: No display variable, no GLFW library, or no window on that display.
    """
    display = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    if not display:
        raise NoDisplay(f"view needs a display: DISPLAY is not set; {DISPLAY_HINT}")
    try:
        import glfw
    except (ImportError, OSError) as err:
        raise NoDisplay(f"view needs GLFW: {err}; {DISPLAY_HINT}") from None
    with warnings.catch_warnings():  # GLFW warns of each failure; the line below says it
        warnings.simplefilter("ignore")
        window = None
        if glfw.init():
            glfw.window_hint(glfw.VISIBLE, glfw.FALSE)
            window = glfw.create_window(16, 16, "probe", None, None)
            glfw.default_window_hints()  # the hints are global: the viewer's must be visible
        if window:
            glfw.destroy_window(window)
            return
        _, description = glfw.get_error()
        glfw.terminate()
    # bytes at run time, though the stubs say str: fsdecode takes either
    detail = os.fsdecode(description) if description else "GLFW failed"
    raise NoDisplay(
        f"view needs a display: cannot open a window on {display} ({detail}); {DISPLAY_HINT}"
    )


def passive_viewer(model: mujoco.MjModel, data: mujoco.MjData) -> Viewer:
    """MuJoCo's passive viewer of `model` and `data`, once a window is known to open.

    Raises:
        NoDisplay: No window can be opened (see `check_display`).
    """
    check_display()
    try:
        import mujoco.viewer
    except (ImportError, RuntimeError) as err:  # RuntimeError: no GLFW library handle
        raise NoDisplay(f"view needs GLFW: {err}; {DISPLAY_HINT}") from None
    before = set(threading.enumerate())
    # The panels would cover most of a small window; Tab and Shift-Tab bring them back.
    handle = mujoco.viewer.launch_passive(model, data, show_left_ui=False, show_right_ui=False)
    return _Window(handle, set(threading.enumerate()) - before)


class _Window:
    """A passive viewer's handle whose `close` also waits for the viewer's threads.

    `Handle.close` only asks the render thread to stop. A process that exits before it
    has (a daemon thread) tears GLFW down under it: a GLXBadDrawable X error from its
    last buffer swap, or a segmentation fault.
    """

    def __init__(self, handle: Any, threads: set[threading.Thread]) -> None:
        self.handle, self.threads = handle, threads

    @property
    def user_scn(self) -> mujoco.MjvScene:
        return self.handle.user_scn

    @property
    def cam(self) -> mujoco.MjvCamera:
        return self.handle.cam

    @property
    def opt(self) -> mujoco.MjvOption:
        return self.handle.opt

    def lock(self) -> contextlib.AbstractContextManager[Any]:
        return self.handle.lock()

    def is_running(self) -> bool:
        return bool(self.handle.is_running())

    def sync(self) -> None:
        self.handle.sync()

    def close(self) -> None:
        self.handle.close()
        for thread in self.threads:
            thread.join(CLOSE_TIMEOUT)
