"""`python -m sim view`: the closed loop in MuJoCo's passive viewer (`sim.outputs.viewer`).

The pacing and the trail are tested on a fake viewer with an injected clock; the command
itself for real, in a window of a virtual X server (Xvfb, Mesa's software GL) when one
can be started, and without a display, where it must say so in one line.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest
from test_outputs_video_obstacles import open_space, room_with_a_leaving_drone, room_with_discs

from controller import link_ends
from helpers import three_links
from sim import Scenario
from sim.cli import main
from sim.outputs import viewer as live
from sim.outputs.pacing import MAX_LAG
from sim.outputs.viewer import view_scenario
from sim.physics.loop import DynamicOptions, simulate_dynamic


class FakeViewer:
    """A passive viewer's handle without a window: it records what each sync shows."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, open_syncs: int) -> None:
        self.model, self.data = model, data
        self.user_scn = mujoco.MjvScene(model, maxgeom=10_000)
        self.cam, self.opt = mujoco.MjvCamera(), mujoco.MjvOption()
        self.open_syncs = open_syncs  # syncs before the "user" closes the window
        self.shown: list[dict[str, Any]] = []
        self.closed = False

    def lock(self) -> contextlib.AbstractContextManager[None]:
        return contextlib.nullcontext()

    def is_running(self) -> bool:
        return len(self.shown) < self.open_syncs

    def sync(self) -> None:
        scene = self.user_scn
        self.shown.append(
            {
                "t": self.data.time,
                "qpos": self.data.qpos.copy(),
                "mocap": self.data.mocap_pos[:, :2].copy(),
                "ngeom": scene.ngeom,
                "types": {int(scene.geoms[i].type) for i in range(scene.ngeom)},
            }
        )
        # What the GUI may do to the MjData it was given (Reset, a push): the run must
        # not feel it.
        mujoco.mj_resetData(self.model, self.data)
        self.data.qvel[:] = 100.0

    def close(self) -> None:
        self.closed = True


class FakeClock:
    """Wall-clock time that passes only by `cost` per reading and by sleeping."""

    def __init__(self, cost: float) -> None:
        self.now, self.cost, self.sleeps = 0.0, cost, 0

    def __call__(self) -> float:
        self.now += self.cost
        return self.now

    def sleep(self, seconds: float) -> None:
        assert seconds > 0
        self.now += seconds
        self.sleeps += 1


def _fake_run(
    scenario: Scenario, speed: float, t_final: float, cost: float = 1e-4, open_syncs: int = 10**9
) -> tuple[dict[str, Any], FakeViewer, FakeClock, list[float]]:
    """view_scenario on a fake viewer and clock; also the fake wall time at each sync."""
    clock = FakeClock(cost)
    viewers: list[FakeViewer] = []
    walls: list[float] = []

    def launch(model: mujoco.MjModel, data: mujoco.MjData) -> FakeViewer:
        viewer = FakeViewer(model, data, open_syncs)
        sync = viewer.sync

        def timed_sync() -> None:
            walls.append(clock.now)
            sync()

        viewer.sync = timed_sync  # type: ignore[method-assign]
        viewers.append(viewer)
        return viewer

    summary = view_scenario(
        scenario, speed=speed, t_final=t_final, launch=launch, clock=clock, sleep=clock.sleep
    )
    return summary, viewers[0], clock, walls


@pytest.mark.parametrize("speed", [1.0, 4.0, 0.5])
def test_wall_time_tracks_simulated_time_over_speed(scenario1: Scenario, speed: float) -> None:
    """At every sync, wall time since the first is simulated time / speed, to a clock tick."""
    t_final = 1.0
    summary, viewer, clock, walls = _fake_run(scenario1, speed, t_final)
    shown_t = np.array([s["t"] for s in viewer.shown])
    wall = np.array(walls) - walls[0]
    # the fake clock advances 1e-4 s per reading; a reading or two lie between pace and sync
    assert np.max(np.abs(wall - shown_t / speed)) < 5e-4
    assert summary.restarts == 0 and clock.sleeps == summary.syncs - 1
    # a sync every speed / 60 s of simulated time: 60 a wall-clock second
    assert summary.syncs == round(t_final * 60 / speed) + 1
    assert np.allclose(np.diff(shown_t), speed / 60, atol=scenario1.dt)
    assert summary.wall_s == pytest.approx(t_final / speed, abs=1e-3)
    assert summary.steps == round(t_final / scenario1.dt) + 1
    assert summary.t_simulated == pytest.approx(t_final)
    assert summary.stop is None and summary.closed_at is None and viewer.closed


def test_a_run_slower_than_asked_is_shown_without_rushing_to_catch_up(
    scenario1: Scenario,
) -> None:
    """Physics behind schedule by more than MAX_LAG: no sleep, pacing restarts each sync."""
    summary, _, clock, _ = _fake_run(scenario1, 1.0, 0.5, cost=2 * MAX_LAG)
    assert clock.sleeps == 0
    assert summary.restarts == summary.syncs - 1 > 0


def test_the_viewer_shows_contacts_the_target_and_a_top_down_camera(
    scenario1: Scenario,
) -> None:
    """Contact points and forces on, site group 1 (the target) shown, a free camera."""
    _, viewer, _, _ = _fake_run(scenario1, 4.0, 0.1)
    flags = viewer.opt.flags
    assert flags[mujoco.mjtVisFlag.mjVIS_CONTACTPOINT] == 1
    assert flags[mujoco.mjtVisFlag.mjVIS_CONTACTFORCE] == 1
    assert viewer.opt.sitegroup[live.TARGET_GROUP] == 1
    assert viewer.model.site("target").group == live.TARGET_GROUP
    assert viewer.cam.type == mujoco.mjtCamera.mjCAMERA_FREE and viewer.cam.elevation == -90


def test_the_trail_is_capsules_in_user_scn_and_stays_within_its_bound(
    scenario1: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Past MAX_TRAIL the trail is thinned, never cut: it still starts where the arm did."""
    monkeypatch.setattr(live, "MAX_TRAIL", 40)
    summary, viewer, _, _ = _fake_run(scenario1, 4.0, 3.0)
    counts = [s["ngeom"] for s in viewer.shown]
    assert max(counts) <= 40 and counts[-1] == summary.trail_points - 1
    assert summary.trail_thinned >= 1
    assert all(s["types"] <= {mujoco.mjtGeom.mjGEOM_CAPSULE} for s in viewer.shown)
    # The first capsule still starts at the end-effector's initial position.
    model = viewer.model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("initial").id)
    mujoco.mj_forward(model, data)
    start = data.site_xpos[model.site("end_effector").id]
    first = viewer.user_scn.geoms[0]
    half = first.mat.reshape(3, 3)[:, 2] * first.size[2]  # a connector runs along its z
    ends = (first.pos - half, first.pos + half)
    assert min(np.linalg.norm(e - start) for e in ends) < 1e-6


def test_what_the_viewer_shows_is_the_run_and_what_it_writes_does_not_reach_it(
    scenario1: Scenario,
) -> None:
    """The state shown at the last sync is the physics' own at that time, although the
    fake GUI resets and pushes the data it was given at every sync."""
    _, viewer, _, _ = _fake_run(scenario1, 1.0, 0.5)
    last = viewer.shown[-1]
    assert last["t"] == pytest.approx(0.5)
    alone = simulate_dynamic(scenario1, scenario1.control_law(), 0.5, DynamicOptions())
    assert np.allclose(last["qpos"], alone.q[-1], rtol=0, atol=1e-12)


def test_closing_the_window_ends_the_run_at_that_time(scenario1: Scenario) -> None:
    """is_running false at the 6th sync: the run ends there, closed_at its time, no error."""
    summary, viewer, _, _ = _fake_run(scenario1, 1.0, 2.0, open_syncs=5)
    assert len(viewer.shown) == 5
    assert summary.closed_at == pytest.approx(5 / 60, abs=scenario1.dt)
    assert summary.t_simulated == summary.closed_at and viewer.closed


@pytest.mark.parametrize("room", [True, False], ids=["room", "open"])
def test_a_three_link_arm_is_shown_whole_with_its_trail_and_framed_from_above(
    room: bool,
) -> None:
    """The generated three-link arm, in Scenario 2's room and without one, 1 s at 4 x:
    each sync shows the run's three joint angles (the last ones the physics' own), the
    trail starts at the three-link end-effector, and the top-down view of a 4:3 window
    holds every link end of every state shown."""
    scenario = three_links(room)
    _, viewer, _, _ = _fake_run(scenario, 4.0, 1.0)
    alone = simulate_dynamic(scenario, scenario.control_law(), 1.0, DynamicOptions())
    q = np.array([s["qpos"] for s in viewer.shown])
    assert q.shape == (16, 3)
    assert np.allclose(q[-1], alone.q[-1], rtol=0, atol=1e-12)
    ends = link_ends(scenario.geometry, q).reshape(-1, 2)
    first = viewer.user_scn.geoms[0]
    half = first.mat.reshape(3, 3)[:, 2] * first.size[2]  # a connector runs along its z
    assert (
        min(np.linalg.norm(e[:2] - ends[2]) for e in (first.pos - half, first.pos + half)) < 1e-6
    )
    cam = viewer.cam
    height = cam.distance * np.tan(np.radians(viewer.model.vis.global_.fovy) / 2)
    apart = np.abs(ends - cam.lookat[:2])
    assert np.all(apart[:, 0] <= 4 / 3 * height) and np.all(apart[:, 1] <= height)


@pytest.mark.parametrize(
    "make",
    [room_with_discs, room_with_a_leaving_drone, open_space],
    ids=["room", "leaving", "open"],
)
def test_the_viewer_shows_every_disc_where_it_is_and_frames_its_whole_path(
    make: Callable[[], Scenario],
) -> None:
    """1 s at 4 x: at each sync each moving disc's mocap pose in the data shown is its
    path's c(t) at that sync's time (although the fake GUI resets that data to t = 0
    after every sync), and the top-down view of a 4:3 window holds every disc's rim at
    every time of the run."""
    scenario = make()
    _, viewer, _, _ = _fake_run(scenario, 4.0, 1.0)
    model = viewer.model
    moving = [d for d in scenario.obstacles if d.moving]
    assert moving and len(viewer.shown) == 16
    for shown in viewer.shown:
        for disc in moving:
            at = shown["mocap"][model.body_mocapid[model.body(disc.name).id]]
            assert np.allclose(at, disc.path.position(shown["t"]), rtol=0, atol=1e-12)
    cam = viewer.cam
    height = cam.distance * np.tan(np.radians(model.vis.global_.fovy) / 2)
    angle = np.linspace(0.0, 2 * np.pi, 64, endpoint=False)
    rim = np.stack((np.cos(angle), np.sin(angle)), 1)
    for disc in scenario.obstacles:
        centres = disc.path.position(np.linspace(0.0, 1.0, 101))
        points = (centres[:, None, :] + disc.radius * rim[None]).reshape(-1, 2)
        apart = np.abs(points - cam.lookat[:2])
        assert np.all(apart[:, 0] <= 4 / 3 * height) and np.all(apart[:, 1] <= height), disc.name


def test_view_refuses_a_speed_that_is_not_positive(capsys: pytest.CaptureFixture[str]) -> None:
    """--speed 0: one line naming the flag, exit code 2."""
    assert main(["view", "scenario1", "--speed", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--speed" in err


def _view_process(env: dict[str, str], cwd: Path, *args: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "sim", "view", "scenario1", *args],
        env=env,
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _without_display() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}


def _unused_display() -> str:
    """An X display number with no server (no socket, no lock file)."""
    n = 90
    while Path(f"/tmp/.X11-unix/X{n}").exists() or Path(f"/tmp/.X{n}-lock").exists():
        n += 1
    return f":{n}"


@pytest.mark.parametrize(
    ("display", "says"),
    [(None, "DISPLAY is not set"), ("unused", "cannot open a window on")],
    ids=["no-variable", "no-server"],
)
def test_without_a_display_view_says_so_in_one_line_and_exits_2(
    tmp_path: Path, display: str | None, says: str
) -> None:
    """No DISPLAY, or one with no X server: one line on stderr, exit 2, nothing written."""
    env = _without_display()
    if display == "unused":
        env["DISPLAY"] = _unused_display()
    process = _view_process(env, tmp_path)
    out, err = process.communicate()
    assert process.returncode == 2, err
    assert out == ""
    assert err.count("\n") == 1 and err.startswith("error: view needs a display: "), err
    assert says in err and "xvfb-run" in err
    assert list(tmp_path.iterdir()) == []


@pytest.fixture
def xvfb() -> Iterator[str]:
    """A virtual X server for the test; its display, e.g. ':5'. Skips when there is none."""
    binary = shutil.which("Xvfb")
    if binary is None:
        pytest.skip("Xvfb not found: the viewer was not tested in a window")
    read, write = os.pipe()
    log = tempfile.TemporaryFile()  # a file, not a pipe that nobody reads and that fills up
    # -displayfd: Xvfb picks a free display and writes its number once it accepts
    # clients. -noreset: no reset when the last client leaves (xwininfo's polls), which
    # would refuse a client connecting during the reset.
    argv = [binary, "-displayfd", str(write), "-screen", "0", "1024x768x24", "-noreset"]
    server = subprocess.Popen(
        [*argv, "-nolisten", "tcp"],
        pass_fds=(write,),
        stdout=subprocess.DEVNULL,
        stderr=log,
    )
    os.close(write)
    try:
        with os.fdopen(read) as numbers:
            number = numbers.readline().strip()
        if not number:
            server.wait()
            log.seek(0)
            lines = log.read().decode(errors="replace").strip().splitlines()
            why = lines[-1] if lines else f"exit code {server.returncode}"
            pytest.skip(f"Xvfb did not start ({why}): the viewer was not tested in a window")
        yield f":{number}"
    finally:
        log.close()
        if server.poll() is None:
            server.terminate()
            try:
                server.wait(10)
            except subprocess.TimeoutExpired:
                server.kill()
                server.wait()


def test_view_runs_the_closed_loop_in_a_window_under_xvfb(xvfb: str, tmp_path: Path) -> None:
    """Under Xvfb, `view scenario1 --t-final 2 --speed 4` opens MuJoCo's window, steps the
    physics to t = 2 s, syncs 60 times a wall-clock second and exits 0."""
    env = _without_display() | {"DISPLAY": xvfb}
    process = _view_process(env, tmp_path, "--t-final", "2", "--speed", "4")
    xwininfo = shutil.which("xwininfo")
    seen = False
    while process.poll() is None and xwininfo is not None and not seen:
        tree = subprocess.run(
            [xwininfo, "-display", xvfb, "-root", "-tree"], capture_output=True, text=True
        ).stdout
        seen = '"MuJoCo : two_link_arm"' in tree
        time.sleep(0.05)
    out, err = process.communicate()
    assert process.returncode == 0, err
    assert err == "", err
    match = re.fullmatch(
        r"scenario1: t = 0\.\.2 s simulated in [\d.]+ s at x4, (\d+) physics steps, "
        r"(\d+) syncs, (\d+) trail points, contacts 0\n",
        out,
    )
    assert match, out
    steps, syncs, points = (int(g) for g in match.groups())
    assert steps == 2001  # t = 0, 0.001, ..., 2 s: MuJoCo stepped the whole run
    assert syncs == round(2 * 60 / 4) + 1
    assert points > 100  # the end-effector moved (5 mm a point)
    if xwininfo is not None:
        assert seen, "no MuJoCo window appeared on the virtual display"
    assert list(tmp_path.iterdir()) == []
