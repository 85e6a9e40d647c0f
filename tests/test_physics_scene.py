"""The MJCF arm and the scenes built from it."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from controller import forward_kinematics
from sim import Scenario
from sim.arm_mjcf import read_arm_properties
from sim.folders import MODELS_DIR
from sim.physics.inverse import InverseDynamics
from sim.physics.loop import DynamicOptions, prepare
from sim.physics.scene import KEYFRAME, build_model, obstacle_names

ARM_XML = MODELS_DIR / "arm.xml"


def test_every_element_of_the_arm_model_has_a_name() -> None:
    """Bodies, joints, geoms, sites, actuators and keys are all named (dm_control style)."""
    root = ET.parse(ARM_XML).getroot()
    sections = [root.find(s) for s in ("worldbody", "actuator", "keyframe", "asset")]
    count = 0
    for section in sections:
        assert section is not None
        for element in section.iter():
            if element is not section and element.tag != "inertial":
                assert element.get("name"), f"unnamed <{element.tag}> {element.attrib}"
                count += 1
    assert count >= 15


def test_the_model_states_its_properties_as_the_header_comment_says() -> None:
    """l1 = l2 = 3, capsules of radius 0.02, link 1 from 0.6, 1 kg rods, Izz = m l^2 / 12."""
    arm = read_arm_properties(ARM_XML)
    assert arm.lengths == (3.0, 3.0) and arm.radii == (0.02, 0.02)
    assert arm.link1_start == pytest.approx(0.6)
    assert arm.masses == (1.0, 1.0)
    model = mujoco.MjModel.from_xml_path(str(ARM_XML))
    for body in ("upper_arm", "forearm"):
        np.testing.assert_allclose(model.body(body).inertia[2], 1.0 * 3.0**2 / 12)
        np.testing.assert_allclose(model.body(body).ipos, (1.5, 0, 0))
    housing = model.geom("shoulder_housing")
    assert housing.size[0] == pytest.approx(0.5)
    assert housing.size[0] < arm.link1_start


@pytest.mark.parametrize("name", ["scenario1", "scenario2"])
def test_the_scene_loads_and_steps_without_warnings(
    name: str, scenario1: Scenario, scenario2: Scenario
) -> None:
    """One second of free fall from the keyframe raises no MuJoCo warning."""
    scenario = scenario1 if name == "scenario1" else scenario2
    model, data = prepare(scenario, DynamicOptions())
    for _ in range(1000):
        mujoco.mj_step(model, data)
    assert not np.any(data.warning.number)
    assert np.all(np.isfinite(data.qpos))


def test_the_rectangle_is_four_static_boxes_and_link_1_is_not_excluded(
    scenario2: Scenario,
) -> None:
    """Walls are box geoms on bodies without joints; link 1 collides with the left wall."""
    model = build_model(scenario2)
    for wall in ("left_wall", "right_wall", "floor", "roof"):
        geom = model.geom(wall)
        assert geom.type[0] == mujoco.mjtGeom.mjGEOM_BOX
        body = model.body(geom.bodyid[0])
        assert body.jntnum[0] == 0 and body.name == wall
    data = mujoco.MjData(model)
    data.qpos[:] = (np.pi / 2, -0.5)  # link 1 upright: its capsule overlaps the wall
    mujoco.mj_forward(model, data)
    pairs = {
        tuple(sorted((model.geom(c.geom1).name, model.geom(c.geom2).name)))
        for c in data.contact[: data.ncon]
    }
    assert ("left_wall", "link1") in pairs


def test_the_physics_model_is_the_scene_without_its_textures(scenario2: Scenario) -> None:
    """prepare's model has no texture, and no material names one, where the scene that
    renders draw with has the MJCF's skybox and checker; both have the same bodies,
    geoms and sensors, and 0.5 s of the same torques from the keyframe, which push both
    links into the left wall and the floor, give the same states, sensors and contacts
    bit for bit."""
    shown = build_model(scenario2)
    model, data = prepare(scenario2, DynamicOptions())
    assert shown.ntex == 2 and model.ntex == 0 and np.all(model.mat_texid == -1)
    for size in ("nbody", "ngeom", "nsensor", "nmat", "nu"):
        assert getattr(model, size) == getattr(shown, size), size
    other = mujoco.MjData(shown)
    mujoco.mj_resetDataKeyframe(shown, other, shown.key(KEYFRAME).id)
    touched = 0
    for _ in range(500):
        data.ctrl[:] = other.ctrl[:] = (300.0, -50.0)
        mujoco.mj_step(model, data)
        mujoco.mj_step(shown, other)
        touched += data.ncon > 0
        for name in ("qpos", "qvel", "sensordata"):
            np.testing.assert_array_equal(getattr(data, name), getattr(other, name), name)
        np.testing.assert_array_equal(data.contact.dist, other.contact.dist)
    assert touched > 0


def test_scenario_1_has_no_walls_but_the_housing(scenario1: Scenario) -> None:
    """Without a rectangle the only obstacle is the shoulder housing."""
    assert obstacle_names(scenario1) == ("shoulder_housing",)
    model = build_model(scenario1)
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "left_wall") == -1


def test_controller_forward_kinematics_equals_the_end_effector_site(scenario2: Scenario) -> None:
    """FK of the controller is where MuJoCo puts the `end_effector` site."""
    model = build_model(scenario2)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(10)
    for q in rng.uniform(-np.pi, np.pi, (50, 2)):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        np.testing.assert_allclose(
            data.site("end_effector").xpos[:2],
            forward_kinematics(scenario2.geometry, q),
            atol=1e-12,
        )


def test_the_keyframe_is_the_scenarios_initial_state(scenario2: Scenario) -> None:
    """Keyframe `initial` holds theta0 and omega0; the target site sits on the target."""
    model = build_model(scenario2)
    key = model.key(KEYFRAME)
    np.testing.assert_allclose(key.qpos, scenario2.theta0)
    np.testing.assert_allclose(key.qvel, scenario2.omega0)
    np.testing.assert_allclose(model.site("target").pos[:2], (2.2, 5.2))


@pytest.mark.parametrize("gravity", [True, False])
def test_inverse_dynamics_torques_reproduce_the_commanded_acceleration(
    gravity: bool, scenario1: Scenario
) -> None:
    """ctrl from mj_inverse, then a forward pass: qacc equals u to 1e-9 relative."""
    from dataclasses import replace

    model = build_model(replace(scenario1, gravity=gravity))
    data = mujoco.MjData(model)
    inverse = InverseDynamics(model)
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(100):
        q = np.array((rng.uniform(0.3, 1.3), rng.uniform(-2.5, -0.3)))
        w, u = rng.normal(0, 2, 2), rng.normal(0, 100, 2)
        data.qpos[:], data.qvel[:] = q, w
        data.ctrl[:] = inverse.torques(q, w, u)
        mujoco.mj_forward(model, data)
        if data.ncon:  # a contact force is the plant's, not in the controller's model
            continue
        np.testing.assert_allclose(data.qacc, u, rtol=1e-9, atol=1e-9)
        checked += 1
    assert checked > 80


def test_the_arm_geoms_are_capsules_in_the_collision_group() -> None:
    """Collision geoms are capsules (group 3) with visual twins of the same shape (group 2)."""
    model = mujoco.MjModel.from_xml_path(str(ARM_XML))
    for name in ("link1", "link2"):
        collision, visual = model.geom(name), model.geom(f"{name}_visual")
        assert collision.type[0] == visual.type[0] == mujoco.mjtGeom.mjGEOM_CAPSULE
        assert (collision.group[0], visual.group[0]) == (3, 2)
        np.testing.assert_allclose(collision.size, visual.size)
        assert visual.contype[0] == visual.conaffinity[0] == 0


def test_m_u_plus_b_is_what_mj_inverse_gives(scenario2: Scenario) -> None:
    """`InverseDynamics.dynamics` (M and b for the CBF's torque rows) agrees with
    `torques` (mj_inverse) at seeded states, to 1e-12 relative."""
    from sim.physics.loop import DynamicOptions, prepare

    model, _ = prepare(scenario2, DynamicOptions())
    inverse = InverseDynamics(model)
    rng = np.random.default_rng(0)
    for _ in range(20):
        q, w, u = rng.normal(size=2), rng.normal(size=2), 100.0 * rng.normal(size=2)
        M, b = inverse.dynamics(q, w)
        tau = inverse.torques(q, w, u)
        np.testing.assert_allclose(M @ u + b, tau, rtol=1e-12, atol=1e-12 * np.abs(tau).max())
