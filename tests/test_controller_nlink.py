"""The law for n links: kinematics, the avoidance set, G and dV/dt for n = 2, 3 and 5."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller import (
    AffineAvoidance,
    ArmGeometry,
    AvoidanceTerm,
    Gains,
    LyapunovController,
    Margins,
    ParameterError,
    Rectangle,
    Target,
    end_effector_jacobian,
    forward_kinematics,
    link_ends,
    paper_avoidance_functions,
)
from controller.laws.apf import ApfGains, PotentialFieldLaw
from controller.laws.cbf import CbfFilter, CbfGains
from helpers import assert_barrier_terms_are_derivatives
from sim.integrate.batch import integrate_batch, states_at_rest
from sim.integrate.kinematic import closed_loop_rhs, split_state
from sim.integrate.options import BatchOptions
from sim.integrate.per_start import integrate_each

# Scenario 2's arm and room, and rooms that a three- and a five-link arm fit in.
ARMS = {
    2: (ArmGeometry((3.0, 3.0)), Rectangle(3.2, 5.5), Target(2.2, 5.2)),
    3: (ArmGeometry((2.0, 2.0, 2.0)), Rectangle(4.5, 5.5), Target(2.5, 4.0)),
    5: (ArmGeometry((1.2, 1.0, 1.4, 0.8, 1.1)), Rectangle(4.0, 4.5), Target(1.5, 3.0)),
}
CLEARANCE = Margins(0.025, 0.025, 0.0417)
H = 1e-6  # central-difference step [m or rad]


def _controller(n: int, margins: Margins | None = None) -> LyapunovController:
    """Every function of the n-link set with a beta of its own (0.5..1.5) and alpha_k
    different per joint, so that a mixed-up index shows."""
    geometry, room, target = ARMS[n]
    functions = paper_avoidance_functions(geometry, room, margins)
    terms = tuple(
        AvoidanceTerm(f, 0.5 + i / len(functions)) for i, f in enumerate(functions.values())
    )
    alpha = tuple(10.0 + 5.0 * k for k in range(n))
    return LyapunovController(geometry, target, Gains(alpha), terms)


def _states(c: LyapunovController, count: int, seed: int, keep_off: float) -> np.ndarray:
    """States x (count, 2 + 2n) with every W_i > keep_off, p 0.01 m off FK(q) at most."""
    n = c.geometry.joints
    rng = np.random.default_rng(seed)
    q = rng.uniform(-2.8, 2.8, (400 * count, n))
    q[:, 0] = rng.uniform(0.1, 1.4, len(q))
    p = forward_kinematics(c.geometry, q) + rng.uniform(-0.01, 0.01, (len(q), 2))
    w = rng.normal(0.0, 1.0, q.shape)
    inside = np.all(c.avoidance_values(p, q) > keep_off, axis=-1)
    x = np.concatenate((p, q, w), axis=-1)[inside][:count]
    assert len(x) == count, "not enough random states inside D(V)"
    return x


@pytest.mark.parametrize("n", [2, 3, 5])
def test_the_jacobian_is_the_derivative_of_forward_kinematics_with_the_carried_p_first(
    n: int,
) -> None:
    """J(FK(q), q) is dFK/dq by central differences; off FK its first column is the
    paper's (-p_y, p_x) of the carried p, the others do not move with p."""
    geometry = ARMS[n][0]
    q = np.random.default_rng(n).uniform(-math.pi, math.pi, (20, n))
    p = forward_kinematics(geometry, q)
    J = end_effector_jacobian(geometry, p, q)
    for k in range(n):
        e = np.zeros(n)
        e[k] = H
        fd = (forward_kinematics(geometry, q + e) - forward_kinematics(geometry, q - e)) / (2 * H)
        np.testing.assert_allclose(J[..., k], fd, atol=1e-8)
    off = p + np.array((0.3, -0.2))
    J_off = end_effector_jacobian(geometry, off, q)
    np.testing.assert_array_equal(J_off[..., 0], np.stack((-off[:, 1], off[:, 0]), -1))
    np.testing.assert_array_equal(J_off[..., 1:], J[..., 1:])


def test_the_links_far_ends_are_the_chain_of_link_vectors() -> None:
    """ends[k] - ends[k-1] has length l_k at angle q_1 + ... + q_k; the last end is FK."""
    geometry = ARMS[5][0]
    q = np.random.default_rng(1).uniform(-math.pi, math.pi, (10, 5))
    ends = link_ends(geometry, q)
    links = np.diff(ends, axis=-2, prepend=0.0)
    np.testing.assert_allclose(
        np.hypot(links[..., 0], links[..., 1]), np.broadcast_to(geometry.lengths, (10, 5))
    )
    angles = np.arctan2(links[..., 1], links[..., 0])
    np.testing.assert_allclose(np.cos(angles - np.cumsum(q, axis=-1)), 1.0)
    np.testing.assert_array_equal(ends[:, -1], forward_kinematics(geometry, q))


def test_two_links_keep_the_papers_ten_names_and_more_links_get_numbered_ones() -> None:
    """n = 2: W1..W10 by today's names, in the paper's order; n = 3: the scheme of
    `paper_avoidance_functions`, link 1's far end against roof and right wall only."""
    assert list(paper_avoidance_functions(*ARMS[2][:2])) == [
        "singular_zero",
        "singular_pi",
        "ee_left_wall",
        "ee_right_wall",
        "ee_floor",
        "ee_roof",
        "link1_floor",
        "link1_left_wall",
        "elbow_roof",
        "elbow_right_wall",
    ]
    assert list(paper_avoidance_functions(*ARMS[3][:2])) == [
        "singular_zero_2",
        "singular_pi_2",
        "singular_zero_3",
        "singular_pi_3",
        "ee_left_wall",
        "ee_right_wall",
        "ee_floor",
        "ee_roof",
        "link1_floor",
        "link1_left_wall",
        "p1_roof",
        "p1_right_wall",
        "p2_left_wall",
        "p2_right_wall",
        "p2_floor",
        "p2_roof",
    ]
    assert len(paper_avoidance_functions(ARMS[5][0], None)) == 8  # singular ones only


@pytest.mark.parametrize("margins", [Margins(), CLEARANCE])
def test_each_wall_function_of_five_links_is_the_margined_distance_of_its_point(
    margins: Margins,
) -> None:
    """W of p{k}_{wall} is the distance of the far end of link k from the wall less the
    elbow margin; ee_{wall} that of the carried p less the end-effector margin; the
    singular pair of joint k is |q_k| and pi - |q_k|."""
    geometry, room, _ = ARMS[5]
    functions = paper_avoidance_functions(geometry, room, margins)
    rng = np.random.default_rng(2)
    q = rng.uniform(-3.0, 3.0, (30, 5))
    p = rng.uniform(-1.0, 5.0, (30, 2))
    ends = link_ends(geometry, q)
    distance = {
        "left_wall": lambda xy: xy[:, 0],
        "right_wall": lambda xy: room.a - xy[:, 0],
        "floor": lambda xy: xy[:, 1],
        "roof": lambda xy: room.b - xy[:, 1],
    }
    checked = 0
    for name, f in functions.items():
        value = f.evaluate(p, q).value[:, 0]
        point, _, wall = name.partition("_")
        if point == "ee":
            expected = distance[wall](p) - margins.end_effector
        elif point.startswith("p"):
            expected = distance[wall](ends[:, int(point[1:]) - 1]) - margins.elbow
        elif name.startswith("singular_zero_"):
            expected = np.abs(q[:, int(name[-1]) - 1])
        elif name.startswith("singular_pi_"):
            expected = math.pi - np.abs(q[:, int(name[-1]) - 1])
        else:
            continue  # link 1's angle bounds: the two-link tests check them
        np.testing.assert_allclose(value, expected, atol=1e-12, err_msg=name)
        checked += 1
    assert checked == len(functions) - 2


@pytest.mark.parametrize("margins", [Margins(), CLEARANCE])
@pytest.mark.parametrize("n", [2, 3, 5])
def test_each_avoidance_gradient_matches_central_differences(n: int, margins: Margins) -> None:
    """dW/dp and dW/dq of every function of the n-link set, at 20 seeded states."""
    geometry, room, _ = ARMS[n]
    rng = np.random.default_rng(10 + n)
    q = rng.uniform(0.1, 2.8, (20, n)) * rng.choice((-1.0, 1.0), (20, n))
    p = rng.uniform(0.2, 3.0, (20, 2))
    for f in paper_avoidance_functions(geometry, room, margins).values():
        value = f.evaluate(p, q)
        assert value.grad_q.shape == (20, 1, n)
        for j in range(2):
            e = np.zeros(2)
            e[j] = H
            fd = (f.evaluate(p + e, q).value - f.evaluate(p - e, q).value) / (2 * H)
            np.testing.assert_allclose(value.grad_p[..., j], fd, atol=1e-8, err_msg=f.name)
        for k in range(n):
            e = np.zeros(n)
            e[k] = H
            fd = (f.evaluate(p, q + e).value - f.evaluate(p, q - e).value) / (2 * H)
            np.testing.assert_allclose(value.grad_q[..., k], fd, atol=1e-8, err_msg=f.name)


@pytest.mark.parametrize("n", [2, 3, 5])
def test_G_is_the_derivative_of_the_potential_as_p_moves_with_q(n: int) -> None:
    """G_k = d/ds V(p + s J[:, k], q + s e_k, 0) at s = 0 (V at rest is the potential
    F (1 + S)), by central differences at 20 seeded states, the clearance margins on."""
    c = _controller(n, CLEARANCE)
    p, q, w = split_state(_states(c, 20, seed=n, keep_off=0.05))
    G = c.evaluate(p, q, w).G
    J = end_effector_jacobian(c.geometry, p, q)
    rest = np.zeros_like(w)
    for k in range(n):
        e = np.zeros(n)
        e[k] = H
        plus = c.evaluate(p + H * J[..., k], q + e, rest).V
        minus = c.evaluate(p - H * J[..., k], q - e, rest).V
        fd = (plus - minus) / (2 * H)
        np.testing.assert_allclose(G[:, k], fd, rtol=1e-6, atol=1e-6 * np.abs(G).max())


@pytest.mark.parametrize("n", [3, 5])
def test_dV_dt_along_the_closed_loop_is_minus_the_sum_of_alpha_w_squared(n: int) -> None:
    """Central differences of V along x' = (J w, w, u) of system (4) equal
    -sum_k alpha_k w_k^2 (rtol 1e-6), at 30 seeded states with p off FK(q)."""
    c = _controller(n)
    x = _states(c, 30, seed=20 + n, keep_off=0.05)
    f = closed_loop_rhs(c, x)

    def V(s: np.ndarray) -> np.ndarray:
        return c.evaluate(*split_state(s)).V

    dV = (V(x + H * f) - V(x - H * f)) / (2 * H)
    w = split_state(x)[2]
    expected = -np.sum(np.array(c.gains.alpha) * w**2, axis=-1)
    np.testing.assert_allclose(dV, expected, rtol=1e-6, atol=1e-6 * np.abs(expected).max())


def test_the_batched_integrator_ends_where_lsoda_does_for_three_links() -> None:
    """Three starts at rest of the three-link arm, 3 s, no settling: the batch's final
    states (n x n implicit solves, LAPACK's eigenpairs) within 1e-4 of LSODA's."""
    c = _controller(3)
    x0 = states_at_rest(c.geometry, split_state(_states(c, 3, seed=4, keep_off=0.2))[1])
    assert np.all(c.avoidance_values(*split_state(x0)[:2]) > 0.1)
    options = BatchOptions(t_final=3.0, settle=False)
    batch = integrate_batch(c, x0, options)
    reference = integrate_each(c, x0, options, tolerances=(1e-10, 1e-12))
    np.testing.assert_allclose(batch.final, reference.final, atol=1e-4)
    assert batch.outcome_names() == reference.outcome_names()


def test_the_cbf_filter_for_three_links_solves_a_qp_of_three_variables() -> None:
    """Its a = dh/dq and c = w^T H w are the first and second differences of h along
    q + s w, and u (3,) satisfies every barrier row at 10 seeded states."""
    geometry, room, target = ARMS[3]
    barriers = tuple(paper_avoidance_functions(geometry, room, CLEARANCE).values())
    cbf = CbfFilter(geometry, target, CbfGains((10.0,) * 3, (30.0,) * 3, 25.0, 10.0), barriers)
    _, q, w = split_state(_states(_controller(3, CLEARANCE), 10, seed=5, keep_off=0.05))
    states = list(zip(forward_kinematics(geometry, q), q, w, strict=True))
    assert_barrier_terms_are_derivatives(cbf, states)
    for p, qi, wi in states:
        solution = cbf.solve(p, qi, wi)
        G, g = solution.rows
        assert solution.u.shape == (3,) and solution.feasible
        assert np.all(G @ solution.u >= g - 1e-6)


def test_the_potential_field_for_five_links_falls_as_minus_kd_w_squared() -> None:
    """Central differences of V along the closed loop equal -sum_k kd_k w_k^2, with
    influence distances wide enough that most of the 30 states are pushed."""
    geometry, room, target = ARMS[5]
    gains = ApfGains((10.0,) * 5, (60.0, 20.0, 30.0, 40.0, 50.0), 0.05, 1.0, 0.5)
    functions = tuple(paper_avoidance_functions(geometry, room).values())
    law = PotentialFieldLaw(geometry, target, gains, functions)
    x = _states(_controller(5), 30, seed=9, keep_off=0.05)
    f = closed_loop_rhs(law, x)

    def V(s: np.ndarray) -> np.ndarray:
        return law.evaluate(*split_state(s)).V

    dV = (V(x + H * f) - V(x - H * f)) / (2 * H)
    expected = -np.sum(np.array(gains.kd) * split_state(x)[2] ** 2, axis=-1)
    np.testing.assert_allclose(dV, expected, rtol=1e-6, atol=1e-6 * np.abs(expected).max())


@pytest.mark.parametrize(
    "make",
    [
        lambda: LyapunovController(ARMS[3][0], ARMS[3][2], Gains((1.0, 1.0)), ()),
        lambda: LyapunovController(
            ARMS[3][0],
            ARMS[3][2],
            Gains((1.0,) * 3),
            (AvoidanceTerm(paper_avoidance_functions(*ARMS[2][:2])["ee_roof"], 1.0),),
        ),
        lambda: AffineAvoidance("odd", "odd", (0.0,) * 10, 1.0),
        lambda: _controller(3).evaluate(np.zeros(2), np.zeros(2), np.zeros(2)),
        lambda: CbfGains((1.0,) * 3, (1.0,) * 2, 1.0, 3.0),
        lambda: ApfGains((1.0, 1.0, 2.0), (1.0,) * 3, 0.0, 1.0, 1.0),
    ],
)
def test_gains_functions_and_states_of_another_number_of_joints_are_refused(
    make: object,
) -> None:
    """Two alphas for three joints, a two-link function on a three-link arm, 10
    coefficients (not 4 n), two angles for three joints, kp and kd of different lengths,
    unequal potential-field kp."""
    with pytest.raises(ParameterError):
        make()  # type: ignore[operator]
