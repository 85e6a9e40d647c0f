"""Discs in the physics and on the kinematic model: a pillar the arm's path crosses, a
disc that moves near the arm (a mocap body), and the compiled loop against the law in
Python and against a plain loop through the bindings with the disc in it."""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest
from test_physics_compiled import count_calls, listed_contacts

import sim.physics.loop as loop
from controller import forward_kinematics
from controller.obstacles import Disc, obstacle_avoidance_functions
from controller.paths import Drift, Orbit
from helpers import link_distances
from sim import Scenario, load_scenario, run
from sim.choices import Variant
from sim.physics import capi, compiled
from sim.physics.inverse import InverseDynamics
from sim.physics.loop import DynamicOptions, prepare, simulate_dynamic
from sim.physics.queries import GeomQueries
from sim.trajectory import Contact, Trajectory

# Scenario 2's link 2 sweeps from below-right of the elbow to above it, straight through
# (1.6, 3.0) in the first second (its axis passes within 3 mm of the centre on the
# kinematic model): a pillar there is crossed unless the law avoids it.
PILLAR = Disc.fixed("pillar", (1.6, 3.0), 0.25)
# A drone that drifts into the arm's final pose and comes within 7 mm of link 2
# in 5 s of the clearance variant.
DRONE = Disc("drone", 0.2, Drift((0.5, 4.5), (0.15, -0.05)))
# The same drift 0.3 m on, within 5 cm of link 2 in 2 s.
NEAR_DRONE = Disc("drone", 0.2, Drift((0.8, 4.4), (0.15, -0.05)))
# Below the arm once it has swung up, on a circle at 0.63 m/s: a second moving body, so
# that the order of the mocap bodies shows.
BIRD = Disc("bird", 0.1, Orbit.through((1.9, 0.6), (1.6, 0.6), 3.0))
# Betas small enough that the arm presses towards the pillar (2.5 cm off it on MuJoCo)
# instead of stopping half a metre short, as it does at the default beta of 1, and
# hardly feels the bird; the drone's are the default.
BETAS = {"pillar": 1e-3, "bird": 1e-3}


def with_discs(
    scenario: Scenario, discs: tuple[Disc, ...], variant: Variant = "clearance", avoid: bool = True
) -> Scenario:
    """The scenario with the discs, their functions' betas those of BETAS; without the
    discs' functions unless `avoid`."""
    s = replace(scenario, obstacles=discs).with_variant(variant)
    functions = obstacle_avoidance_functions(s.geometry, discs)
    names = tuple(functions)
    betas = tuple(
        (name, BETAS[f.obstacle.name]) for name, f in functions.items() if f.obstacle.name in BETAS
    )
    return replace(s, beta=s.beta + betas, without=() if avoid else names)


def pairs(trajectory: Trajectory) -> set[str]:
    return {f"{c.geom1}|{c.geom2}" for c in trajectory.contacts}


# A pillar each arm's path crosses, and the link that crosses it: Scenario 2's link 2
# (above), and the three-link arm's link 3 as it swings down through (2.2, 3.3).
CROSSED = {
    "scenario2": (PILLAR, 2),
    "scenario3": (Disc.fixed("pillar", (2.2, 3.3), 0.15), 3),
}


@pytest.fixture(scope="module")
def scenarios(scenario2: Scenario) -> dict[str, Scenario]:
    return {"scenario2": scenario2, "scenario3": load_scenario("scenario3")}


@pytest.mark.parametrize("name", list(CROSSED))
def test_without_its_functions_the_arm_runs_into_the_pillar_on_mujoco(
    scenarios: dict[str, Scenario], name: str
) -> None:
    """The clearance variant with the pillar's functions left out: within 1 s the link
    that crosses it touches it, and nothing else is touched (Scenario 2: link 2, 746
    records from 0.255 s, 4.9 mm deep; the three-link arm: link 3)."""
    pillar, link = CROSSED[name]
    s = with_discs(scenarios[name], (pillar,), avoid=False)
    tr = run(s, "dynamic", t_final=1.0).trajectory
    assert not any(f.startswith("pillar") for f in tr.names)
    assert len(tr.contacts) > 100 and pairs(tr) == {f"link{link}|pillar"}
    assert tr.min_clearance[f"link{link}|pillar"] < -1e-3
    column = tr.clearance_names.index(f"link{link}|pillar")
    assert tr.clearance is not None and np.min(tr.clearance[:, column]) < 0


@pytest.mark.parametrize("name", list(CROSSED))
def test_the_compiled_loop_records_the_pillars_contacts_as_the_bindings_list_them(
    scenarios: dict[str, Scenario], name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The same 1 s: the compiled loop reads every contact of the crossing link with
    the pillar itself (Scenario 2: 746 records; the three-link arm: 635), coming back
    once, done; they are those a plain loop through the bindings lists, times, pairs
    and depths bit for bit."""
    pillar, link = CROSSED[name]
    s = with_discs(scenarios[name], (pillar,), avoid=False)
    *_, listed = plain_loop(s, 1.0)
    codes = count_calls(monkeypatch)
    tr = simulate_dynamic(s, s.controller(), 1.0, DynamicOptions())
    assert tr.contacts == listed and len(listed) > 100
    assert {(c.geom1, c.geom2) for c in listed} == {(f"link{link}", "pillar")}
    assert codes == {compiled.DONE: 1}


@pytest.mark.parametrize("name", list(CROSSED))
def test_with_its_functions_the_arm_stays_clear_of_the_pillar_on_mujoco(
    scenarios: dict[str, Scenario], name: str
) -> None:
    """The same run with them for 3 s: no contact at all, every link's W positive, and
    the crossing link's capsule at least the 5 mm safety gap off the cylinder though
    pressed within 5 cm of it (Scenario 2: 24.5 mm; the three-link arm: 22.9 mm); the
    sensor's clearance the closed form of the test, link axis to centre less R and the
    link's radius, at every sample to 1e-9."""
    pillar, link = CROSSED[name]
    scenario = scenarios[name]
    tr = run(with_discs(scenario, (pillar,)), "dynamic", t_final=3.0).trajectory
    assert tr.contacts == [] and tr.stop is None
    assert 0.005 < tr.min_clearance[f"link{link}|pillar"] < 0.05
    assert all(tr.min_W[f"pillar_link{k}"] > 0 for k in range(1, link + 1))
    assert tr.clearance is not None and np.all(tr.clearance > 0)
    axis = link_distances(scenario.geometry.lengths, tr.q, pillar.path.position(0.0))
    column = tr.clearance_names.index(f"link{link}|pillar")
    np.testing.assert_allclose(
        tr.clearance[:, column],
        axis[:, link - 1] - pillar.radius - scenario.arm.link_radius,
        rtol=0,
        atol=1e-9,
    )


@pytest.mark.parametrize(
    ("name", "variant"),
    [("scenario2", "paper"), ("scenario2", "clearance"), ("scenario3", "clearance")],
)
def test_on_the_kinematic_model_the_pillars_functions_keep_every_link_off_it(
    scenarios: dict[str, Scenario], name: str, variant: Variant
) -> None:
    """3 s of system (4), the distance of each link's axis to the pillar's centre from the
    sampled angles by the closed form: without the functions the crossing link passes
    within R / 10 of the centre (Scenario 2: 4 mm paper, 2.6 mm clearance; the three-link
    arm 2.1 mm); with them every link stays beyond R plus the variant's margin (0;
    0.025 m), the crossing link within 5 cm of that."""
    pillar, link = CROSSED[name]
    scenario = scenarios[name]
    margin = with_discs(scenario, (pillar,), variant).margins().end_effector
    centre = pillar.path.position(0.0)
    lengths = scenario.geometry.lengths
    s = with_discs(scenario, (pillar,), variant, avoid=False)
    crossing = run(s, "kinematic", t_final=3.0).trajectory
    assert crossing.stop is None
    assert np.min(link_distances(lengths, crossing.q, centre)[:, link - 1]) < pillar.radius / 10
    tr = run(with_discs(scenario, (pillar,), variant), "kinematic", t_final=3.0).trajectory
    assert tr.stop is None and len(tr.t) == 301
    distances = link_distances(lengths, tr.q, centre)
    assert np.all(distances > pillar.radius + margin)
    assert np.min(distances[:, link - 1]) < pillar.radius + margin + 0.05


def positions_seen(
    s: Scenario, t_final: float, names: tuple[str, ...]
) -> tuple[Trajectory, list[tuple[float, np.ndarray]]]:
    """A run with an observer that records, after each mj_step1, the time and where
    MuJoCo's geoms `names` are (what collisions and sensors saw)."""
    seen: list[tuple[float, np.ndarray]] = []

    def observe(model: mujoco.MjModel, data: mujoco.MjData, _: list[Contact]) -> None:
        seen.append((data.time, np.array([data.geom(n).xpos[:2] for n in names])))

    tr = simulate_dynamic(s, s.controller(), t_final, DynamicOptions(), observe)
    return tr, seen


def test_a_disc_moving_near_the_arm_is_where_its_path_says_and_never_touched(
    scenario2: Scenario,
) -> None:
    """The drone drifting into the arm's way and the bird on its circle, 5 s of the
    clearance variant: no contact, the drone's capsule clearance under 1 cm but above the
    5 mm safety gap (6.9 mm); each sample's mocap position its own disc's path at the
    sample's time to 1e-12, at every step the geoms where the path is at data.time, and
    link 2's sensor clearance the closed form at the path's centre to 1e-9."""
    s = with_discs(scenario2, (DRONE, BIRD))
    tr, seen = positions_seen(s, 5.0, ("drone", "bird"))
    assert tr.stop is None and tr.contacts == [] and tr.clearance is not None
    assert 0.005 < tr.min_clearance["link2|drone"] < 0.01
    assert tr.min_W["drone_link2"] > 0
    assert tr.mocap_positions is not None and tr.mocap_positions.shape == (501, 2, 2)
    assert len(seen) == 5001  # every step
    for i, disc in enumerate((DRONE, BIRD)):
        at = tr.mocap_names.index(disc.name)
        np.testing.assert_allclose(
            tr.mocap_positions[:, at], disc.path.position(tr.t), rtol=0, atol=1e-12
        )
        np.testing.assert_allclose(
            [xy[i] for _, xy in seen],
            disc.path.position(np.array([t for t, _ in seen])),
            rtol=0,
            atol=1e-12,
        )
        axis = [
            link_distances(s.geometry.lengths, tr.q[j : j + 1], c)[0, 1]
            for j, c in enumerate(disc.path.position(tr.t))
        ]
        np.testing.assert_allclose(  # the sensor saw the disc where its path is
            tr.clearance[:, tr.clearance_names.index(f"link2|{disc.name}")],
            np.array(axis) - disc.radius - s.arm.link_radius,
            rtol=0,
            atol=1e-9,
        )
    travelled = np.hypot(*(tr.mocap_positions[-1, 0] - tr.mocap_positions[0, 0]))
    assert travelled == pytest.approx(5.0 * DRONE.path.speed, rel=1e-9)


def test_on_the_kinematic_model_a_moving_discs_W_is_taken_where_the_disc_is_at_each_time(
    scenario2: Scenario,
) -> None:
    """5 s of system (4) with the drone and the bird: each sample's W of every link and
    disc the closed form at the disc's centre at the sample's time to 1e-9, all positive;
    link 2 comes within 3 cm of the drone's R plus the margin (2.3 mm)."""
    s = with_discs(scenario2, (DRONE, BIRD))
    tr = run(s, "kinematic", t_final=5.0).trajectory
    assert tr.stop is None and len(tr.t) == 501
    R_plus = {d.name: d.radius + s.margins().end_effector for d in (DRONE, BIRD)}
    closest = np.inf
    for disc in (DRONE, BIRD):
        axis = np.array(
            [
                link_distances(s.geometry.lengths, tr.q[j : j + 1], c)[0]
                for j, c in enumerate(disc.path.position(tr.t))
            ]
        )
        for k in (1, 2):
            W = tr.W[:, tr.names.index(f"{disc.name}_link{k}")]
            closed = 0.5 * (axis[:, k - 1] ** 2 - R_plus[disc.name] ** 2)
            np.testing.assert_allclose(W, closed, rtol=0, atol=1e-9)
            assert np.all(W > 0)
        if disc is DRONE:
            closest = float(np.min(axis[:, 1])) - R_plus["drone"]
    assert 0 < closest < 0.03


def plain_loop(
    s: Scenario, t_final: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[Contact]]:
    """mocap_pos = c(k dt), mj_step1, the law at t = k dt, mj_inverse, ctrl, mj_step2:
    states, mocap positions and clearances every 10 steps, contacts."""
    model, data = prepare(s, DynamicOptions())
    inverse, queries = InverseDynamics(model), GeomQueries.of(model, s)
    controller = s.controller()
    moving = [d for d in s.obstacles if d.moving]
    mocap = [model.body_mocapid[model.body(d.name).id] for d in moving]
    states, where, clearances, contacts = [], [], [], []
    n = round(t_final / s.dt)
    for k in range(n + 1):
        for disc, i in zip(moving, mocap, strict=True):
            data.mocap_pos[i, :2] = disc.path.position(k * s.dt)
        mujoco.mj_step1(model, data)
        contacts += listed_contacts(model, data, s)
        q, w = data.qpos.copy(), data.qvel.copy()
        u = controller.evaluate(forward_kinematics(controller.geometry, q), q, w, k * s.dt).u
        if k % 10 == 0:
            states.append(np.concatenate((q, w)))
            where.append(data.mocap_pos[:, :2].copy())
            clearances.append(queries.clearances(data))
        if k == n:
            break
        data.ctrl[:] = inverse.torques(q, w, u)
        mujoco.mj_step2(model, data)
    return np.array(states), np.array(where), np.array(clearances), contacts


FIELDS = ("t", "p", "q", "w", "V", "W", "tau", "clearance", "mocap_positions")


@pytest.mark.parametrize("discs", [(PILLAR,), (NEAR_DRONE, BIRD)], ids=["fixed", "moving"])
def test_the_compiled_loop_with_discs_is_the_law_in_python_and_the_plain_loop(
    scenario2: Scenario, monkeypatch: pytest.MonkeyPatch, discs: tuple[Disc, ...]
) -> None:
    """2 s with the pillar or the two moving discs, W of link 2 and the first disc under
    0.05 m^2 (the pillar's 0.0055, the drone's 0.0105): the compiled loop and the loop
    that hands the law to Python each step give the same numbers bit for bit; a plain
    loop through the bindings the same states and clearances to 1e-12, the same mocap
    positions and contact records."""
    s = with_discs(scenario2, discs)
    assert s.controller().compiled_table() is not None
    fast = simulate_dynamic(s, s.controller(), 2.0, DynamicOptions())
    states, where, clearances, contacts = plain_loop(s, 2.0)
    monkeypatch.setattr(loop, "COMPILED", False)
    slow = simulate_dynamic(s, s.controller(), 2.0, DynamicOptions())
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)
    assert fast.min_W == slow.min_W and fast.min_clearance == slow.min_clearance
    assert fast.contacts == slow.contacts == contacts
    np.testing.assert_allclose(np.hstack((fast.q, fast.w)), states, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(fast.mocap_positions, where)
    np.testing.assert_allclose(fast.clearance, clearances, rtol=0, atol=1e-12)
    assert fast.min_W[f"{discs[0].name}_link2"] < 0.05


def test_the_interpreted_loop_moves_the_discs_as_the_compiled_one(
    scenario2: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """On a MuJoCo the compiled loop is not declared for, its own code interpreted: 0.5 s
    with the two moving discs, the same numbers and mocap positions bit for bit."""
    s = with_discs(scenario2, (NEAR_DRONE, BIRD))
    fast = simulate_dynamic(s, s.controller(), 0.5, DynamicOptions())
    monkeypatch.setattr(capi, "available", lambda: False)
    monkeypatch.setattr(loop, "_NOTICES", set())
    slow = simulate_dynamic(s, s.controller(), 0.5, DynamicOptions())
    assert fast.mocap_names == slow.mocap_names == ("drone", "bird")
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)


@pytest.mark.parametrize("disc", [DRONE, BIRD], ids=["drift", "orbit"])
def test_a_mocap_body_jumps_at_most_its_paths_speed_times_dt_a_step(
    scenario2: Scenario, disc: Disc
) -> None:
    """Sampled every step for 1 s: consecutive mocap positions differ by at most
    speed * dt (the drift by exactly that, the orbit by its chord), and by more than
    0.999 of it: MuJoCo's moving disc jumps each step by the largest amount its path
    allows and no more."""
    s = with_discs(scenario2, (disc,))
    tr = run(s, "dynamic", t_final=1.0, output_step=s.dt).trajectory
    assert tr.mocap_positions is not None and len(tr.t) == 1001
    np.testing.assert_allclose(np.diff(tr.t), s.dt, rtol=1e-9)
    jumps = np.hypot(*np.diff(tr.mocap_positions[:, 0], axis=0).T)
    largest = disc.path.speed * s.dt
    assert np.max(jumps) <= largest * (1 + 1e-9)
    assert np.min(jumps) > 0.999 * largest
