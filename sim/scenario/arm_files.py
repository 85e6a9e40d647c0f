"""The arm model a scenario runs on: its MJCF read, or the arm generated from its `[arm]`
table (`sim.arm_model`), as an editable MuJoCo spec and as the files that hash it."""

from __future__ import annotations

import mujoco

from sim.arm_mjcf import ModelFiles, load_arm_spec, read_model_files
from sim.arm_model import ArmDesign
from sim.scenario.spec import ScenarioSpec


def arm_spec(s: ScenarioSpec) -> mujoco.MjSpec:
    """The arm alone as an editable spec: its MJCF, or the arm generated from `arm`."""
    if s.model_path is None:
        return ArmDesign.of(s.arm).spec()
    return load_arm_spec(s.model_path)


def model_files(s: ScenarioSpec) -> ModelFiles:
    """The arm MJCF and its includes as read now (a generated arm's text)."""
    if s.model_path is None:
        return ArmDesign.of(s.arm).files()
    return read_model_files(s.model_path)
