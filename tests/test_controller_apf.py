"""The potential-field law (controller/laws/apf.py): its gradient, its energy, its gains and
its runs on MuJoCo."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from controller import (
    AvoidanceFunction,
    AvoidanceValue,
    Margins,
    Rectangle,
    end_effector_jacobian,
    forward_kinematics,
    inverse_kinematics,
    paper_avoidance_functions,
)
from controller.avoidance import AffineAvoidance
from controller.laws.apf import APF_DEFAULT, ApfGains, PotentialFieldLaw
from controller.obstacles import Disc, obstacle_avoidance_functions
from controller.params import ArmGeometry, ParameterError, Target
from helpers import link_distances
from sim import Scenario, run
from sim.physics.loop import DynamicOptions, simulate_dynamic
from sim.trajectory import Trajectory, time_to_reach

# Influence distances that most states of either scenario lie inside, several at once.
WIDE = ApfGains(kp=(10.0, 10.0), kd=(60.0, 20.0), eta=0.05, rho_m=1.0, rho_rad=0.5)


@pytest.fixture(params=["scenario1", "scenario2"])
def clearance(request: pytest.FixtureRequest) -> Scenario:
    """Each built-in scenario with the clearance margins."""
    scenario: Scenario = request.getfixturevalue(request.param)
    return scenario.with_variant("clearance")


def _law(scenario: Scenario, gains: ApfGains = APF_DEFAULT) -> PotentialFieldLaw:
    """The potential-field law on the scenario's avoidance functions."""
    functions = tuple(t.function for t in scenario.controller().terms)
    return PotentialFieldLaw(scenario.geometry, scenario.target, gains, functions)


def _rho(law: PotentialFieldLaw) -> np.ndarray:
    """The influence distance of each of the law's functions (k,) [m or rad]."""
    return np.array([law.gains.rho(f.unit) for f in law.functions])


def _states(
    law: PotentialFieldLaw, n: int, seed: int, keep_off: float, off_rho: float = 0.0
) -> np.ndarray:
    """Seeded states x = (p, q, w) (n, 6) with every W_i > keep_off and at least off_rho
    from its influence distance (U's curvature jumps there), p near FK(q)."""
    rng = np.random.default_rng(seed)
    m = 400 * n
    q = rng.uniform(-math.pi, math.pi, (m, 2))
    p = forward_kinematics(law.geometry, q) + rng.normal(0.0, 0.01, q.shape)
    w = rng.normal(0.0, 2.0, q.shape)
    W = law.avoidance_values(p, q)
    inside = np.all((W > keep_off) & (np.abs(W - _rho(law)) >= off_rho), axis=-1)
    x = np.concatenate((p, q, w), axis=-1)[inside][:n]
    assert len(x) == n, "not enough random states inside D(V)"
    return x


def _potential(law: PotentialFieldLaw, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """U = V at rest: the potential without the kinetic term."""
    return law.evaluate(p, q, np.zeros_like(q)).V


def _pushed(law: PotentialFieldLaw, x: np.ndarray) -> np.ndarray:
    """Which states lie inside some influence distance (..., k) -> (...)."""
    return np.any(law.avoidance_values(x[:, 0:2], x[:, 2:4]) < _rho(law), axis=-1)


@pytest.mark.parametrize("gains", [APF_DEFAULT, WIDE], ids=["default", "wide"])
def test_the_gradient_term_is_the_derivative_of_the_potential_along_the_motion(
    clearance: Scenario, gains: ApfGains
) -> None:
    """G_j against central differences of U along p' = J e_j, q' = e_j, at 200 seeded
    states in D(V), many of them inside influence distances (rtol 1e-6)."""
    law = _law(clearance, gains)
    x = _states(law, 200, seed=1, keep_off=0.005)
    p, q = x[:, 0:2], x[:, 2:4]
    G = law.evaluate(p, q, x[:, 4:6]).G
    J = end_effector_jacobian(law.geometry, p, q)
    h = 1e-6
    for j in range(2):
        dq = np.zeros_like(q)
        dq[:, j] = 1.0
        dp = J[:, :, j]
        fd = _potential(law, p + h * dp, q + h * dq) - _potential(law, p - h * dp, q - h * dq)
        fd /= 2 * h
        np.testing.assert_allclose(G[:, j], fd, rtol=1e-6, atol=1e-7 * np.abs(G).max())
    assert np.sum(_pushed(law, x)) >= (20 if gains is WIDE else 1)


def test_V_falls_as_minus_kd_w_squared_along_the_kinematic_closed_loop(
    clearance: Scenario,
) -> None:
    """Central differences of V along x' = (J w, w, u) equal -kd1 w1^2 - kd2 w2^2
    (rtol 1e-6), wide influence distances, 200 seeded states. Central differences need
    the curvature bounded along the step h x' (x' reaches 1e4 by a wall): every W_i >
    0.05 and none within 0.01 of its rho_i, where U's curvature jumps."""
    law = _law(clearance, WIDE)
    x = _states(law, 200, seed=2, keep_off=0.05, off_rho=0.01)
    p, q, w = x[:, 0:2], x[:, 2:4], x[:, 4:6]
    J = end_effector_jacobian(law.geometry, p, q)
    f = np.concatenate((np.einsum("nij,nj->ni", J, w), w, law.evaluate(p, q, w).u), axis=-1)
    h = 1e-6

    def V(s: np.ndarray) -> np.ndarray:
        return law.evaluate(s[:, 0:2], s[:, 2:4], s[:, 4:6]).V

    dV = (V(x + h * f) - V(x - h * f)) / (2 * h)
    kd1, kd2 = law.gains.kd
    expected = -kd1 * w[:, 0] ** 2 - kd2 * w[:, 1] ** 2
    np.testing.assert_allclose(dV, expected, rtol=1e-6, atol=1e-6 * np.abs(expected).max())
    assert np.sum(_pushed(law, x)) >= 20


def _attractor(law: PotentialFieldLaw, x: np.ndarray) -> tuple[np.ndarray, ...]:
    """u, G and V of the attractor alone, written out here."""
    p, q, w = x[:, 0:2], x[:, 2:4], x[:, 4:6]
    J = end_effector_jacobian(law.geometry, p, q)
    e = p - (law.target.x, law.target.y)
    JTe = np.stack(
        (J[:, 0, 0] * e[:, 0] + J[:, 1, 0] * e[:, 1], J[:, 0, 1] * e[:, 0] + J[:, 1, 1] * e[:, 1]),
        axis=-1,
    )
    kp, kd = np.array(law.gains.kp), np.array(law.gains.kd)
    u = -kd * w - kp * JTe
    V = 0.5 * kp[0] * (e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1])
    V = V + 0.5 * (w[:, 0] * w[:, 0] + w[:, 1] * w[:, 1])
    return u, kp * JTe, V


def test_outside_every_influence_distance_the_law_is_the_attractor_alone(
    clearance: Scenario,
) -> None:
    """Where every W_i >= rho_i, u = -kd w - kp J^T e, G = kp J^T e and V = U_att + 1/2
    |w|^2 to the last bit; with eta = 0, the same at every state, pushed or not."""
    law = _law(clearance)
    x = _states(law, 300, seed=3, keep_off=1e-3)
    free = x[~_pushed(law, x)]
    assert len(free) >= 200
    for state, model in ((free, law), (x, _law(clearance, dataclasses.replace(WIDE, eta=0.0)))):
        out = model.evaluate(state[:, 0:2], state[:, 2:4], state[:, 4:6])
        u, G, V = _attractor(model, state)
        np.testing.assert_array_equal(out.u, u)
        np.testing.assert_array_equal(out.G, G)
        np.testing.assert_array_equal(out.V, V)


class UserDisc(AvoidanceFunction):
    """A user's obstacle, not affine: the end-effector outside a disc of radius 0.5 at
    (1, 4), W = |p - c|^2 - 0.25 [m^2, counted as m]."""

    name = "disc"
    description = "end-effector outside a disc of radius 0.5 at (1, 4)"

    def evaluate(self, p: np.ndarray, q: np.ndarray, t: float = 0.0) -> AvoidanceValue:
        d = p - (1.0, 4.0)
        value = np.einsum("...i,...i->...", d, d) - 0.25
        return AvoidanceValue(
            value[..., None], (2 * d)[..., None, :], np.zeros_like(q)[..., None, :]
        )


def test_a_user_avoidance_function_among_the_papers_keeps_G_the_gradient() -> None:
    """A disc between two affine walls (NumPy's path, the order of W kept): G matches
    central differences of U, W its functions in order, a batch row by row."""
    geometry = ArmGeometry((3.0, 3.0))
    walls = paper_avoidance_functions(geometry, Rectangle(3.2, 5.5), Margins())
    functions = (walls["singular_zero"], UserDisc(), walls["ee_roof"])
    law = PotentialFieldLaw(geometry, Target(2.2, 5.2), WIDE, functions)
    x = _states(law, 100, seed=4, keep_off=0.01)
    p, q, w = x[:, 0:2], x[:, 2:4], x[:, 4:6]
    out = law.evaluate(p, q, w)
    np.testing.assert_allclose(out.W[:, 1], np.sum((p - (1.0, 4.0)) ** 2, axis=1) - 0.25)
    np.testing.assert_allclose(out.W[:, 2], 5.5 - p[:, 1])
    J = end_effector_jacobian(geometry, p, q)
    h = 1e-6
    for j in range(2):
        dq = np.zeros_like(q)
        dq[:, j] = 1.0
        fd = _potential(law, p + h * J[:, :, j], q + h * dq)
        fd = (fd - _potential(law, p - h * J[:, :, j], q - h * dq)) / (2 * h)
        np.testing.assert_allclose(out.G[:, j], fd, rtol=1e-6, atol=1e-7 * np.abs(out.G).max())
    for i in range(0, len(x), 10):
        one = law.watch(p[i], q[i], w[i])
        np.testing.assert_array_equal(one.u, out.u[i])
        np.testing.assert_array_equal(law.command(p[i], q[i], w[i], None).u, out.u[i])
        assert one.V == out.V[i] and one.W.shape == (3,)


def test_each_avoidance_function_says_whether_it_is_measured_in_metres_or_radians() -> None:
    """Half-planes of the end-effector and elbow in metres, joint bounds in radians; a
    user's function in metres unless it says otherwise; any other unit is refused."""
    functions = paper_avoidance_functions(ArmGeometry((3.0, 3.0)), Rectangle(3.2, 5.5))
    for name, f in functions.items():
        expected = "m" if name.startswith(("ee_", "elbow_")) else "rad"
        assert f.unit == expected, name
    assert {n for n, f in functions.items() if f.unit == "rad"} == {
        "singular_zero",
        "singular_pi",
        "link1_floor",
        "link1_left_wall",
    }
    assert UserDisc().unit == "m"
    with pytest.raises(ParameterError, match="unit"):
        AffineAvoidance("x", "x", (0.0,) * 8, 1.0, "deg")


@pytest.mark.parametrize(
    ("change", "name"),
    [
        ({"kp": (0.0, 0.0)}, "kp"),
        ({"kp": (-1.0, -1.0)}, "kp"),
        ({"kp": (math.nan, math.nan)}, "kp"),
        ({"kp": (10.0, 20.0)}, "kp"),
        ({"kp": (2e6, 2e6)}, "kp"),
        ({"kp": (1.0,)}, "kp"),
        ({"kd": (0.0, 1.0)}, "kd"),
        ({"kd": (1.0, math.inf)}, "kd"),
        ({"kd": (True, 1.0)}, "kd"),
        ({"eta": -1e-3}, "eta"),
        ({"eta": math.nan}, "eta"),
        ({"eta": 1e7}, "eta"),
        ({"rho_m": 0.0}, "rho_m"),
        ({"rho_rad": -0.1}, "rho_rad"),
        ({"rho_rad": math.inf}, "rho_rad"),
    ],
)
def test_gains_outside_their_range_are_refused_by_name(change: dict, name: str) -> None:
    """Each bad gain is a ParameterError whose one line names it."""
    with pytest.raises(ParameterError, match=f"gain {name} ") as err:
        dataclasses.replace(APF_DEFAULT, **change)
    assert "\n" not in str(err.value)


def test_each_target_lies_outside_every_influence_distance_of_the_default_gains(
    clearance: Scenario,
) -> None:
    """At the target configuration on the start's side of theta2 = 0 (the branch the arm
    cannot leave) every W_i >= rho_i, so U's minimum is p* itself, not beside it."""
    law = _law(clearance)
    target = np.array((law.target.x, law.target.y))
    branches = inverse_kinematics(law.geometry, target)
    q = next(b for b in branches if np.sign(b[1]) == np.sign(clearance.theta0[1]))
    W = law.avoidance_values(forward_kinematics(law.geometry, q), q)
    assert np.all(W >= _rho(law)), dict(zip(law.names, W - _rho(law), strict=True))


def _run(scenario: Scenario, gains: ApfGains, t_final: float) -> Trajectory:
    law = _law(scenario, gains)
    return simulate_dynamic(scenario, law, t_final, DynamicOptions(dt=scenario.dt))


# Each run as long as it takes to be within 0.01 m: Scenario 1 reaches at about 11.1 s,
# Scenario 2 at about 1.1 s.
REACH_BY = {"scenario1": 12.0, "scenario2": 1.5}


def test_on_mujoco_the_default_gains_reach_each_target_without_touching_a_wall(
    clearance: Scenario,
) -> None:
    """Clearance margins, the scenario's start, MuJoCo under the default gains: within
    0.01 m of the target and staying there, no stop, no contact, every clearance > 0."""
    tr = _run(clearance, APF_DEFAULT, REACH_BY[clearance.name])
    distance = tr.distance((clearance.target.x, clearance.target.y))
    assert tr.stop is None and tr.contacts == []
    assert min(tr.min_clearance.values()) > 0.0
    assert distance[-1] < 0.01 and time_to_reach(tr.t, distance, 0.01) is not None


def test_on_mujoco_a_strong_push_traps_scenario_2_against_the_right_wall(
    scenario2: Scenario,
) -> None:
    """eta = 0.01 with kp = 5: the push of link 1's bound and of the right wall cancels
    the pull where link 2 must swing up past them. By 1 s the arm is at rest 2.7 m from
    the target, touching nothing: a local minimum of U, not a crossing."""
    s = scenario2.with_variant("clearance")
    tr = _run(s, dataclasses.replace(APF_DEFAULT, eta=0.01, kp=(5.0, 5.0)), 2.0)
    distance = tr.distance((s.target.x, s.target.y))
    late = tr.t >= 1.0
    assert tr.stop is None and tr.contacts == []
    assert np.all(distance[late] > 2.5) and np.ptp(distance[late]) < 1e-3
    assert np.max(np.abs(tr.w[late])) < 1e-2
    assert min(tr.min_W[n] for n in ("link1_left_wall", "ee_right_wall")) < 0.05


def test_a_discs_push_starts_at_its_influence_level_a_clearance_of_rho_m(
    scenario2: Scenario,
) -> None:
    """Scenario 2's start at rest, a disc off the middle of link 2 (clearance margins):
    at the clearance rho_m its W is `level`; 1 mm farther the law is the attractor alone
    to the last bit; 1 mm nearer it adds eta (1/W - 1/level) / W^2 dW/dq (rtol 1e-9)."""
    s = scenario2.with_variant("clearance")
    q = np.radians(s.theta0)
    p = forward_kinematics(s.geometry, q)
    x = np.concatenate((p, q, np.zeros(2)))[None, :]
    phi = q[0] + q[1]
    elbow = s.geometry.lengths[0] * np.array([math.cos(q[0]), math.sin(q[0])])
    middle = elbow + 0.5 * s.geometry.lengths[1] * np.array([math.cos(phi), math.sin(phi)])
    normal = np.array([math.sin(phi), -math.cos(phi)])  # away from link 1
    R = 0.2 + s.margins().end_effector
    u_att = _attractor(_law(s), x)[0]
    for beyond in (0.0, 1e-3, -1e-3):
        x_c, y_c = middle + (R + APF_DEFAULT.rho_m + beyond) * normal
        disc = Disc.fixed("pillar", (float(x_c), float(y_c)), 0.2)
        functions = tuple(obstacle_avoidance_functions(s.geometry, (disc,), R - 0.2).values())
        law = PotentialFieldLaw(s.geometry, s.target, APF_DEFAULT, functions)
        level = APF_DEFAULT.level(functions[1])
        value = functions[1].evaluate(p, q).value[0]
        np.testing.assert_allclose(level, 0.5 * ((R + 0.1) ** 2 - R**2), rtol=1e-12)
        assert law.avoidance_values(p, q)[0] > level  # link 1 is far
        u = law.evaluate(x[:, 0:2], x[:, 2:4], x[:, 4:6]).u
        if beyond == 0.0:
            np.testing.assert_allclose(value, level, rtol=1e-9)
        elif beyond > 0.0:
            assert value > level
            np.testing.assert_array_equal(u, u_att)
        else:
            push = APF_DEFAULT.eta * (1 / value - 1 / level) / value**2
            gradient = functions[1].evaluate(p, q).grad_q[0]
            assert value < level and push > 0.0
            np.testing.assert_allclose(u[0] - u_att[0], push * gradient, rtol=1e-9)


# A pillar on link 2's path in Scenario 2, which the law blind to it runs through.
PILLAR = Disc.fixed("pillar", (1.8, 2.5), 0.2)


@pytest.mark.parametrize("mode", ["kinematic", "dynamic"])
def test_the_law_repels_the_arm_from_a_pillar_on_its_path(scenario2: Scenario, mode: str) -> None:
    """Scenario 2, clearance, 0.3 s under the default gains. Blind to the pillar (its
    functions left out) the arm passes through it: a link's axis within R + r + delta =
    0.225 m of its centre on the kinematic model (0.032 m, by the closed form), contacts
    on MuJoCo. With them: no stop, every W > 0 (link 2's down to 3.9e-3 m^2), no contact
    and a positive clearance (22 mm)."""
    scenario = dataclasses.replace(scenario2.with_variant("clearance"), obstacles=(PILLAR,))
    names = ("pillar_link1", "pillar_link2")
    law = scenario.with_law("apf")
    blind = run(dataclasses.replace(law, without=names), mode, t_final=0.3).trajectory
    tr = run(law, mode, t_final=0.3).trajectory
    assert tr.stop is None and min(tr.min_W[n] for n in names) > 0.0
    assert np.min(tr.W) > 0.0
    if mode == "dynamic":
        assert blind.contacts and tr.contacts == []
        assert min(v for k, v in tr.min_clearance.items() if "pillar" in k) > 0.0
    else:
        centres = PILLAR.path.position(blind.t)
        reach = link_distances(scenario.geometry.lengths, blind.q, centres)
        assert np.min(reach) < PILLAR.radius + scenario.margins().end_effector
