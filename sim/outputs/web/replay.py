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

import math
from pathlib import Path

import mujoco
import numpy as np

from controller.types import IndexArray
from sim.choices import Array
from sim.limits import OUTPUT_STEP
from sim.outputs.files import write_text
from sim.outputs.video.ghost import Ghost
from sim.outputs.web.document import (
    LABELS,
    VERSION,
    Frames,
    Mark,
    SceneDocument,
    document_json,
    readout,
    stop_mark,
)
from sim.outputs.web.page import single_page
from sim.outputs.web.scene import ghost_poses, model_poses, rounded, scene_layout, scene_model
from sim.physics.mocap import mocap_paths, place_obstacles
from sim.scenario import Scenario
from sim.trajectory import Trajectory

FRAME_STEP = 0.02  # [s] between frames: 50 a second, smooth at any replay speed to 1x
# Frames at most: a 12-link arm's frame is about 2 kB, so that a replay and its page stay
# under 10 MB however long the run (a longer run's frames are further apart).
MAX_FRAMES = 4000


def replay_document(
    scenario: Scenario, trajectory: Trajectory, ghost: Ghost | None
) -> SceneDocument:
    """The scene document of a dynamic run of `scenario`, its ghost the kinematic run's
    arm when given."""
    samples = trajectory.t.size
    stride = max(1, round(FRAME_STEP / _sample_step(trajectory)), math.ceil(samples / MAX_FRAMES))
    picked = np.arange(0, trajectory.t.size, stride, dtype=np.intp)
    if picked[-1] != trajectory.t.size - 1:
        picked = np.append(picked, trajectory.t.size - 1)  # the run's last state shown
    t_end = float(trajectory.t[-1])
    model = scene_model(scenario, t_end)
    layout = scene_layout(model, ghost)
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
    if trajectory.stop is not None:
        marks.append(stop_mark(trajectory.stop))
    return tuple(sorted(marks, key=lambda m: (m.t, m.kind, m.label)))


def write_replay_json(path: Path, document: SceneDocument) -> None:
    """The document as JSON, for the page of the shared assets (`?data=`)."""
    write_text(path, document_json(document))


def write_replay_page(path: Path, document: SceneDocument) -> None:
    """One HTML file that plays the document with no server: the page, its style, its
    script and the document inline."""
    write_text(path, single_page(document_json(document)))


def _sample_step(trajectory: Trajectory) -> float:
    """The trajectory's sample step [s] (`OUTPUT_STEP` for a single sample)."""
    return float(trajectory.t[1] - trajectory.t[0]) if trajectory.t.size > 1 else OUTPUT_STEP


def _values(scenario: Scenario, trajectory: Trajectory, picked: IndexArray) -> Array:
    """`readout` at the picked samples, the contacts since the frame before."""
    target = np.array((scenario.target.x, scenario.target.y))
    t = trajectory.t[picked]
    distance = np.linalg.norm(trajectory.p[picked] - target, axis=1)
    times = np.sort([c.t for c in trajectory.contacts])
    contacts = np.diff(np.searchsorted(times, t, side="right"), prepend=0)
    return readout(t, distance, trajectory.V[picked], trajectory.W[picked], contacts)


def _status(trajectory: Trajectory) -> tuple[str, ...]:
    """Lines that say how the run ended."""
    lines = [f"t = 0..{trajectory.t[-1]:g} s on MuJoCo"]
    episodes = len(trajectory.contact_episodes)
    lines.append(f"{episodes} contact episode{'s' * (episodes != 1)}")
    if trajectory.stop is not None:
        lines.append(f"STOPPED: {trajectory.stop.message}")
    return tuple(lines)
