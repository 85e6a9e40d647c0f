"""A finished dynamic run as a page that plays it in 3D in a browser (`static/`): the
scene document of the run, written as JSON beside the page's shared assets, or as one
self-contained HTML file.

The frames are the run's own samples (`sim.trajectory.Trajectory`: the joint angles
MuJoCo integrated, and where the physics had the moving obstacles), put into the same
model by `mj_kinematics` to pose each drawn geom: nothing is simulated here. The slider
is marked where something happened: the start of each contact episode, each barrier
crossing (a W_i at or below 0 at a sample, or the stop that says so), and where a run
stopped early.
"""

from __future__ import annotations

import html
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import mujoco
import numpy as np

from controller.types import IndexArray
from sim.choices import Array
from sim.json_document import INLINE, TIME, json_value
from sim.limits import OUTPUT_STEP
from sim.outputs.files import strict_json, write_text
from sim.outputs.video.ghost import Ghost
from sim.outputs.web.scene import (
    SceneLayout,
    ghost_poses,
    model_poses,
    rounded,
    scene_layout,
    scene_model,
)
from sim.physics.mocap import mocap_paths, place_obstacles
from sim.scenario import Scenario
from sim.trajectory import Trajectory

STATIC = Path(__file__).with_name("static")
PAGE, SCRIPT, STYLE = STATIC / "viewer.html", STATIC / "viewer.js", STATIC / "viewer.css"
FRAME_STEP = 0.02  # [s] between frames: 50 a second, smooth at any replay speed to 1x
VERSION = 1  # of the scene document the page reads
LABELS = ("t [s]", "distance to target [m]", "V", "min W", "contacts")
MarkKind = Literal["contact", "crossing", "stop"]


@dataclass(frozen=True)
class Mark:
    """Something the slider marks.

    Attributes:
        t: When [s].
        kind: "contact" (an episode starts), "crossing" (a barrier reached) or "stop".
        label: What: the pair in contact, the function, the stop's message.
    """

    t: float = field(metadata=TIME)
    kind: MarkKind
    label: str


@dataclass(frozen=True)
class Frames:
    """The run's frames.

    Attributes:
        t: Times (f,) [s].
        poses: Each moving geom's position [m] and quaternion per frame (f, 7 g).
        ee: The end-effector per frame (f, 3) [m].
        values: The readout's values per frame (f, len(LABELS)).
    """

    t: Array
    poses: Array
    ee: Array
    values: Array


@dataclass(frozen=True)
class SceneDocument:
    """What `static/viewer.js` plays (its module docstring has the layout).

    Attributes:
        version: Of the layout.
        title: The scenario's name.
        subtitle: Variant, law and mode.
        layout: Geoms, camera and target, written in place (`INLINE`).
        labels: The readout's rows.
        dt: Between frames [s].
        frames: The frames, or None for a live view.
        marks: The slider's marks.
        status: Lines under the readout.
    """

    version: int
    title: str
    subtitle: str
    layout: SceneLayout = field(metadata=INLINE)
    labels: tuple[str, ...]
    dt: float
    frames: Frames | None
    marks: tuple[Mark, ...]
    status: tuple[str, ...]


def replay_document(
    scenario: Scenario, trajectory: Trajectory, ghost: Ghost | None
) -> SceneDocument:
    """The scene document of a dynamic run of `scenario`, its ghost the kinematic run's
    arm when given."""
    stride = max(1, round(FRAME_STEP / _sample_step(trajectory)))
    picked = np.arange(0, trajectory.t.size, stride, dtype=np.intp)
    if picked[-1] != trajectory.t.size - 1:
        picked = np.append(picked, trajectory.t.size - 1)  # the run's last state shown
    t_end = float(trajectory.t[-1])
    model = scene_model(scenario, t_end)
    layout = scene_layout(model, scenario, ghost is not None)
    data = mujoco.MjData(model)
    _, paths = mocap_paths(model, scenario)
    centre = np.empty((3, 2))
    poses, ee = [], []
    for i in picked:
        t = float(trajectory.t[i])
        data.qpos[:] = trajectory.q[i]
        place_obstacles(paths, t, data.mocap_pos, data.mocap_quat, centre)
        mujoco.mj_kinematics(model, data)
        pose = model_poses(data, layout)
        if ghost is not None:
            pose = np.concatenate((pose, ghost_poses(ghost, t)))
        poses.append(pose.reshape(-1))
        ee.append([*trajectory.p[i], 0.0])
    frames = Frames(
        rounded(trajectory.t[picked]),
        rounded(np.array(poses)),
        rounded(np.array(ee)),
        _values(scenario, trajectory, picked),
    )
    return SceneDocument(
        VERSION,
        scenario.name,
        f"{scenario.variant} variant, {scenario.law_label}, dynamic (MuJoCo)",
        layout,
        LABELS,
        float(np.round(stride * _sample_step(trajectory), 9)),
        frames,
        run_marks(trajectory),
        _status(trajectory),
    )


def run_marks(trajectory: Trajectory) -> tuple[Mark, ...]:
    """The slider's marks of a run, by time: contact episodes' starts, crossings, stop."""
    marks = [Mark(e.start, "contact", f"{e.geom1}|{e.geom2}") for e in trajectory.contact_episodes]
    for column, name in enumerate(trajectory.names):
        W = trajectory.W[:, column]
        for i in np.flatnonzero((W[1:] <= 0.0) & (W[:-1] > 0.0)) + 1:
            marks.append(Mark(float(trajectory.t[i]), "crossing", f"{name} reached 0"))
    stop = trajectory.stop
    if stop is not None:
        marks.append(Mark(stop.time, "crossing" if stop.crossed else "stop", stop.message))
    return tuple(sorted(marks, key=lambda m: (m.t, m.kind, m.label)))


def write_replay_json(path: Path, document: SceneDocument) -> None:
    """The document as JSON, for the page of the shared assets (`?data=`)."""
    write_text(path, document_json(document))


def write_replay_page(path: Path, document: SceneDocument) -> None:
    """One HTML file that plays the document with no server: the page, its style, its
    script and the document inline."""
    write_text(path, single_page(document_json(document)))


def document_json(document: SceneDocument) -> str:
    """Compact JSON of the document."""
    return json.dumps(strict_json(json_value(document)), separators=(",", ":"), allow_nan=False)


def single_page(document: str) -> str:
    """`static/viewer.html` with its style, script and the document `document` (JSON) in
    it."""
    page = PAGE.read_text()
    style = f"<style>\n{STYLE.read_text()}</style>"
    script = f"<script>\n{SCRIPT.read_text()}</script>"
    # "</" inside a script element would end it; JSON allows "<\/".
    escaped = document.replace("</", "<\\/")
    data = f"<script>window.SCENE_DOCUMENT = {escaped};</script>"
    for line, content in (
        ('<link rel="stylesheet" href="viewer.css">', style),
        ("<!-- SCENE_DOCUMENT -->", data),
        ('<script src="viewer.js"></script>', script),
    ):
        if page.count(line) != 1:
            raise RuntimeError(f"{PAGE} must hold {html.escape(line)} once")
        page = page.replace(line, content)
    return page


def _sample_step(trajectory: Trajectory) -> float:
    """The trajectory's sample step [s] (`OUTPUT_STEP` for a single sample)."""
    return float(trajectory.t[1] - trajectory.t[0]) if trajectory.t.size > 1 else OUTPUT_STEP


def _values(scenario: Scenario, trajectory: Trajectory, picked: IndexArray) -> Array:
    """`LABELS`' values at the picked samples: time, distance to the target, V, the
    smallest W and the contacts since the frame before."""
    target = np.array((scenario.target.x, scenario.target.y))
    t = trajectory.t[picked]
    distance = np.linalg.norm(trajectory.p[picked] - target, axis=1)
    W = trajectory.W[picked]
    min_W = W.min(axis=1) if W.shape[1] else np.full(t.size, np.nan)
    times = np.sort([c.t for c in trajectory.contacts])
    contacts = np.diff(np.searchsorted(times, t, side="right"), prepend=0)
    values = np.stack((t, distance, trajectory.V[picked], min_W, contacts), axis=1)
    return np.asarray(np.round(values, 6) + 0.0, np.float64)


def _status(trajectory: Trajectory) -> tuple[str, ...]:
    """Lines that say how the run ended."""
    lines = [f"t = 0..{trajectory.t[-1]:g} s on MuJoCo"]
    episodes = len(trajectory.contact_episodes)
    lines.append(f"{episodes} contact episode{'s' * (episodes != 1)}")
    if trajectory.stop is not None:
        lines.append(f"STOPPED: {trajectory.stop.message}")
    return tuple(lines)
