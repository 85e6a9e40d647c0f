"""The browser replay's scene document (`sim.outputs.web`): what the page draws is the
physics run's own state, marked where it touched, crossed or stopped."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from sim import Scenario
from sim.cli import main
from sim.outputs.video.ghost import Ghost
from sim.outputs.web import replay
from sim.outputs.web.document import document_json
from sim.outputs.web.page import single_page
from sim.outputs.web.replay import FRAME_STEP, replay_document, run_marks
from sim.outputs.web.scene import scene_layout, scene_model
from sim.physics.loop import DynamicOptions, simulate_dynamic
from sim.runner import run
from sim.scenario import load_scenario
from sim.stop import Stop
from sim.trajectory import Contact

SPAN = 1.6  # [s]: Scenario 2's link 1 meets the left wall at 1.182 s


@pytest.fixture(scope="module")
def scenario2() -> Scenario:
    return load_scenario("scenario2")


def test_each_frame_poses_the_geoms_where_mujoco_had_them_at_that_time(
    scenario2: Scenario,
) -> None:
    """The document's poses of link 2's visual geom are MuJoCo's own at every frame of
    the run (an observer reads geom_xpos during the physics), to the document's 10 um."""
    seen: dict[float, np.ndarray] = {}

    def observe(model: mujoco.MjModel, data: mujoco.MjData, _: list[Contact]) -> None:
        seen[round(data.time, 6)] = data.geom_xpos[model.geom("link2_visual").id].copy()

    simulate_dynamic(scenario2, scenario2.control_law(), SPAN, DynamicOptions(), observe)
    result = run(scenario2, "dynamic", t_final=SPAN)
    document = replay_document(scenario2, result.trajectory, None)
    assert document.frames is not None
    names = [document.layout.geoms[i].name for i in document.layout.moving]
    column = 7 * names.index("link2_visual")
    checked = 0
    for t, pose in zip(document.frames.t, document.frames.poses, strict=True):
        if round(float(t), 6) in seen:
            assert np.abs(pose[column : column + 3] - seen[round(float(t), 6)]).max() <= 1e-5
            checked += 1
    assert checked >= SPAN / FRAME_STEP - 1
    assert document.frames.t[-1] == pytest.approx(SPAN)


def test_the_slider_is_marked_where_link_1_meets_the_wall(scenario2: Scenario) -> None:
    """Scenario 2's contact episode starts at 1.182 s: one contact mark there, naming it."""
    marks = run_marks(run(scenario2, "dynamic", t_final=SPAN).trajectory)
    assert [(m.kind, m.label) for m in marks] == [("contact", "link1|left_wall")]
    assert marks[0].t == pytest.approx(1.182, abs=1e-9)


def test_a_barrier_reached_and_a_stop_are_marked_at_their_times(scenario2: Scenario) -> None:
    """A W column that reaches 0 at a sample is a crossing there; a stop is marked at its
    time with its message (a run's trajectory with W and the stop changed)."""
    trajectory = run(scenario2, "dynamic", t_final=0.3).trajectory
    W = trajectory.W.copy()
    W[20:, 0] = -1.0
    stop = Stop(kind="crossed", time=0.25, function=trajectory.names[0], message="W reached 0")
    marks = run_marks(dataclasses.replace(trajectory, W=W, stop=stop))
    assert [(m.t, m.kind) for m in marks] == [
        (pytest.approx(trajectory.t[20]), "crossing"),
        (0.25, "crossing"),
    ]
    assert marks[0].label == f"{trajectory.names[0]} reached 0"
    assert marks[1].label == "W reached 0"


def test_the_ghost_is_the_kinematic_arm_capsule_for_capsule(scenario2: Scenario) -> None:
    """Each ghost capsule's ends, from its pose and size, are the kinematic run's joints."""
    result = run(scenario2, "dynamic", t_final=0.5)
    ghost = Ghost.of(scenario2, 0.5, FRAME_STEP)
    document = replay_document(scenario2, result.trajectory, ghost)
    assert document.frames is not None
    layout = document.layout
    t = float(document.frames.t[10])
    joints = ghost.joints(t)
    order = list(layout.moving)
    for k in range(2):
        index = layout.ghost[k]
        geom = layout.geoms[index]
        pose = document.frames.poses[10][7 * order.index(index) : 7 * order.index(index) + 7]
        axis = np.empty(9)
        mujoco.mju_quat2Mat(axis, pose[3:])
        half = geom.size[1] * axis.reshape(3, 3)[:, 2]
        np.testing.assert_allclose(pose[:3] + half, joints[k + 1], atol=1e-4)


def test_the_layout_draws_the_room_the_arm_and_a_moving_box(tmp_path: Path) -> None:
    """The crate example: walls and floor fixed, links and the crate moving (its mocap
    body), the links' hidden collision twins left out."""
    scenario = load_scenario("models/examples/scenario2-crate.toml")
    layout = scene_layout(scene_model(scenario, 1.0), None)
    kinds = {g.name: (g.type, g.moving) for g in layout.geoms}
    assert kinds["left_wall"] == ("box", False) and kinds["crate"] == ("box", True)
    assert kinds["link1_visual"] == ("capsule", True) and "link1" not in kinds
    assert layout.camera.elevation == -90.0


def test_the_single_page_holds_its_script_style_and_data_and_fetches_nothing(
    scenario2: Scenario,
) -> None:
    """`render --html`'s page: no src= or href= to anything, the document parses back."""
    document = replay_document(scenario2, run(scenario2, "dynamic", t_final=0.2).trajectory, None)
    page = single_page(document_json(document))
    assert 'src="' not in page and 'href="viewer' not in page
    data = page.split("window.SCENE_DOCUMENT = ", 1)[1].split(";</script>", 1)[0]
    parsed = json.loads(data.replace("<\\/", "</"))
    assert parsed["title"] == "scenario2" and len(parsed["frames"]["t"]) == 11


def test_render_html_writes_one_page_and_says_what_it_holds(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "s2.html"
    assert main(["render", "scenario2", "--html", "--t-final", "0.4", "--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert f"{out}: 21 frames" in said and str(out.stat().st_size) in said


@pytest.mark.parametrize("flag", [["--compare", "paper,clearance"], ["--size", "320x240"]])
def test_render_html_refuses_a_videos_option_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], flag: list[str]
) -> None:
    out = tmp_path / "x.html"
    assert main(["render", "scenario2", "--html", *flag, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and flag[0] in err and not out.exists()


def test_the_replay_documents_the_demo_wrote_are_small_enough_for_the_site() -> None:
    """Each committed replay document is under 10 MB with the page's assets (counted
    once), and its frames are FRAME_STEP apart."""
    assets = sum(p.stat().st_size for p in Path("sim/outputs/web/static").iterdir())
    documents = sorted(Path("renders").glob("*-replay.json"))
    assert len(documents) == 4
    for path in documents:
        assert path.stat().st_size + assets < 10_000_000
        frames = json.loads(path.read_text())["frames"]["t"]
        assert math.isclose(frames[1] - frames[0], FRAME_STEP)


def test_a_long_run_is_thinned_to_at_most_max_frames_ending_at_its_last_state(
    scenario2: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """However long the run, at most MAX_FRAMES frames (and the last state), evenly
    spaced: a page and its data stay under 10 MB."""
    monkeypatch.setattr(replay, "MAX_FRAMES", 40)
    trajectory = run(scenario2, "dynamic", t_final=2.0).trajectory  # 201 samples
    document = replay_document(scenario2, trajectory, None)
    assert document.frames is not None
    t = document.frames.t
    assert len(t) <= 41 and t[-1] == trajectory.t[-1]
    assert document.dt == pytest.approx(0.06) and np.allclose(np.diff(t)[:-1], 0.06)
