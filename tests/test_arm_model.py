"""The generated n-link arm: read back as a given MJCF is, its dynamics, its contacts."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from sim import Scenario, load_scenario
from sim.arm_mjcf import load_arm_spec, read_arm_properties
from sim.arm_model import ArmDesign
from sim.errors import ScenarioError
from sim.folders import MODELS_DIR
from sim.physics.loop import DynamicOptions, simulate_dynamic
from sim.physics.queries import GeomQueries
from sim.physics.scene import crossing_pairs
from sim.scenario.file import parse_scenario

THREE = ArmDesign(lengths=(2.0, 1.5, 1.0), radius=0.03, masses=(1.2, 0.8, 0.5))


def uniform(n: int, length: float = 1.2) -> ArmDesign:
    """n links of `length` [m], arm.xml's radius and 1 kg each."""
    return ArmDesign(lengths=(length,) * n, radius=0.02, masses=(1.0,) * n)


def test_a_generated_arm_is_read_back_as_the_design_it_was_made_from() -> None:
    """Lengths, radii and masses per link, link 1 beyond a housing of min(0.5, l1 / 6)."""
    arm = THREE.properties()
    assert arm.lengths == THREE.lengths and arm.masses == THREE.masses
    assert arm.radii == (0.03, 0.03, 0.03)
    assert arm.link1_start == pytest.approx(1.2 * 2.0 / 6)
    assert arm.link_geoms == ("link1", "link2", "link3")
    assert ArmDesign.of(arm) == THREE


def test_a_model_with_another_number_of_hinges_than_the_lengths_is_refused_first() -> None:
    """Two hinges in arm.xml, three lengths asked for: one ScenarioError naming both."""
    with pytest.raises(ScenarioError, match="has 2 joints but the scenario's arm gives 3"):
        read_arm_properties(MODELS_DIR / "arm.xml", links=3)


def test_two_generated_links_run_as_models_arm_xml_does(scenario2: Scenario) -> None:
    """Scenario 2 without its `model` key: the same dynamic run, contact included, to
    1e-12 (the generated model differs from arm.xml only in names and a collision bit
    that two links, adjacent, never use)."""
    document = scenario2.resolved()
    del document["model"]
    generated = parse_scenario(document, scenario2.source)
    assert generated.model_path is None
    options = DynamicOptions(dt=scenario2.dt)
    runs = [simulate_dynamic(s, s.control_law(), 1.5, options) for s in (scenario2, generated)]
    assert runs[0].contacts, "the run should include link 1's contact with the left wall"
    for field in ("q", "w", "tau"):
        np.testing.assert_allclose(getattr(runs[1], field), getattr(runs[0], field), atol=1e-12)
    assert runs[1].contacts == runs[0].contacts


def cross(a: np.ndarray, b: np.ndarray) -> float:
    """z of the cross product of two vectors of the plane."""
    return float(a[0] * b[1] - a[1] * b[0])


def newton_euler(design: ArmDesign, q: np.ndarray, w: np.ndarray, qacc: np.ndarray) -> np.ndarray:
    """Joint torques of a planar chain of uniform rods under gravity -9.81 m/s^2 along y,
    by the recursive Newton-Euler equations written in the world frame [N m]."""
    lengths, masses = np.array(design.lengths), np.array(design.masses)
    phi, omega, alpha = np.cumsum(q), np.cumsum(w), np.cumsum(qacc)
    along = np.stack((np.cos(phi), np.sin(phi)), axis=1)
    normal = np.stack((-np.sin(phi), np.cos(phi)), axis=1)
    gravity = np.array((0.0, -9.81))
    origin = np.zeros(2)  # acceleration of link k's hinge [m/s^2]
    centre = []
    for k, length in enumerate(lengths):
        centre.append(origin + (alpha[k] * normal[k] - omega[k] ** 2 * along[k]) * length / 2)
        origin = origin + (alpha[k] * normal[k] - omega[k] ** 2 * along[k]) * length
    tau, force, moment = np.zeros(len(lengths)), np.zeros(2), 0.0  # from link k + 1
    for k in reversed(range(len(lengths))):
        net = masses[k] * (centre[k] - gravity)
        half, whole = along[k] * lengths[k] / 2, along[k] * lengths[k]
        moment = (
            masses[k] * lengths[k] ** 2 / 12 * alpha[k]
            + cross(half, net)
            + cross(whole, force)
            + moment
        )
        force, tau[k] = net + force, moment
    return tau


def test_mj_inverse_of_a_generated_three_link_arm_is_newton_euler() -> None:
    """qfrc_inverse at seeded (q, w, qacc), gravity in the plane, equals the recursive
    Newton-Euler torques of uniform rods to 1e-9 (contacts off: random postures cross)."""
    model = THREE.spec().compile()
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    data = mujoco.MjData(model)
    rng = np.random.default_rng(22)
    for _ in range(50):
        q, w, qacc = rng.uniform(-np.pi, np.pi, 3), rng.normal(0, 2, 3), rng.normal(0, 20, 3)
        data.qpos[:], data.qvel[:], data.qacc[:] = q, w, qacc
        mujoco.mj_inverse(model, data)
        np.testing.assert_allclose(
            data.qfrc_inverse, newton_euler(THREE, q, w, qacc), rtol=1e-9, atol=1e-9
        )


@pytest.mark.parametrize("n", [2, 3, 5])
def test_a_generated_arm_compiles_and_steps_driven_by_its_motors_without_warnings(n: int) -> None:
    """Two seconds of sinusoidal torques from the straight pose: no MuJoCo warning, a
    finite state, and each motor's force is its command on its own joint."""
    model = uniform(n).spec().compile()
    data = mujoco.MjData(model)
    for step in range(2000):
        data.ctrl[:] = 2.0 * np.sin(1e-3 * step + np.arange(n))
        mujoco.mj_step(model, data)
    assert not np.any(data.warning.number)
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.qfrc_actuator, data.ctrl, rtol=1e-12)
    assert np.all(np.abs(data.ctrl) > 0.1)


def test_links_that_are_not_adjacent_collide_and_the_contact_is_reported() -> None:
    """Link 3 folded across link 1 touches it; straight, nothing touches. Two links of
    arm.xml can never cross, so its scene has no such pair."""
    spec = uniform(3, length=2.0).spec()
    links = ("link1", "link2", "link3")
    assert crossing_pairs(spec, links) == [("link1", "link3")]
    assert crossing_pairs(load_arm_spec(MODELS_DIR / "arm.xml"), links[:2]) == []
    model = spec.compile()
    data = mujoco.MjData(model)
    ids = {model.geom(name).id: name for name in (*links, "shoulder_housing")}
    arm = frozenset(i for i, name in ids.items() if name in links)
    queries = GeomQueries(arm, frozenset(ids) - arm, (), ids)
    mujoco.mj_forward(model, data)
    assert queries.contacts(data) == []
    data.qpos[:] = (0.0, 2.5, 2.5)  # link 3 crosses link 1 at x = 0.75
    mujoco.mj_forward(model, data)
    assert {(c.geom1, c.geom2) for c in queries.contacts(data)} == {("link3", "link1")}


def test_the_generated_arm_is_the_one_the_committed_reports_ran_on() -> None:
    """A report records its arm's SHA-256, and `run --from-report` refuses an arm that
    changed: the three-link arm generated today hashes as Scenario 3's committed reports
    recorded it, so that they still rerun."""
    scenario = load_scenario("scenario3")
    assert scenario.model_path is None  # a generated arm
    for name in ("paper-lyapunov-kinematic", "clearance-lyapunov-dynamic"):
        report = json.loads((MODELS_DIR.parent / "renders" / f"scenario3-{name}.json").read_text())
        assert report["model_sha256"] == scenario.model_files().sha256()
