"""The control law: generic form against the paper's closed forms, gradients, dV/dt."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller import (
    ArmGeometry,
    AvoidanceTerm,
    AvoidanceValue,
    Gains,
    LyapunovController,
    Margins,
    ParameterError,
    Rectangle,
    Target,
    end_effector_jacobian,
    forward_kinematics,
    paper_avoidance_functions,
)
from controller.closed_form import scenario1_G, scenario2_G
from sim.integrate.kinematic import closed_loop_rhs
from sim.scenario import Scenario

GEOMETRY = ArmGeometry((3.0, 3.0))
RECTANGLE = Rectangle(3.2, 5.5)


def random_states(
    controller: LyapunovController, n: int, seed: int, keep_off: float = 1e-3
) -> np.ndarray:
    """States x (n, 6) with every W_i > keep_off, p near FK(q) as in Table V's start."""
    rng = np.random.default_rng(seed)
    m = 200 * n
    q = np.stack((rng.uniform(-math.pi, math.pi, m), rng.uniform(-math.pi, math.pi, m)), -1)
    p = forward_kinematics(controller.geometry, q) + rng.normal(0.0, 0.01, q.shape)
    w = rng.normal(0.0, 2.0, q.shape)
    inside = np.all(controller.avoidance_values(p, q) > keep_off, axis=-1)
    x = np.concatenate((p, q, w), axis=-1)[inside][:n]
    assert len(x) == n, "not enough random states inside D(V)"
    return x


def test_generic_G_equals_corrected_G1_G2_of_scenario_1(scenario1: Scenario) -> None:
    """G = J^T dV/dp + dV/dq is the paper's (G1, G2) with the squares of G2 restored."""
    c = scenario1.controller()
    x = random_states(c, 500, seed=1)
    G = c.evaluate(x[:, 0:2], x[:, 2:4], x[:, 4:6]).G
    beta = dict(scenario1.beta)
    ref = scenario1_G(x, (4.0, 4.0), 3.0, (beta["singular_zero"], beta["singular_pi"]))
    np.testing.assert_allclose(G, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_generic_G_equals_printed_G3_G4_of_scenario_2(scenario2: Scenario) -> None:
    """G = J^T dV/dp + dV/dq is the paper's (G3, G4) term by term."""
    c = scenario2.controller()
    x = random_states(c, 500, seed=2)
    G = c.evaluate(x[:, 0:2], x[:, 2:4], x[:, 4:6]).G
    beta = tuple(dict(scenario2.beta).values())
    ref = scenario2_G(x, (2.2, 5.2), 3.0, 3.0, 3.2, 5.5, beta)
    np.testing.assert_allclose(G, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize("n", [1, 500, 4000])
def test_the_compiled_law_on_one_state_and_on_batches_is_the_closed_form(
    scenario2: Scenario, n: int
) -> None:
    """`controller.laws.lyapunov_compiled.law`, one state at a time or a parallel batch, is
    (G3, G4)."""
    from controller.compiled import affine_one, angles_one
    from controller.laws.lyapunov_compiled import PARALLEL_FROM, law

    c = scenario2.controller()
    x = random_states(c, 500, seed=8)
    x = np.tile(x, (n // len(x) + 1, 1))[:n] if n >= len(x) else x[:n]
    beta_t = tuple(dict(scenario2.beta).values())
    ref = scenario2_G(x, (2.2, 5.2), 3.0, 3.0, 3.2, 5.5, beta_t)
    table = c.compiled_table()
    assert table is not None
    A, c_, beta, gains = table.A, table.c, table.beta, table.gains
    k = len(beta)
    one = np.empty((len(x), 2))
    W, gp, gq, out = np.empty(k), np.empty((k, 2)), np.empty((k, 2)), np.empty(4)
    trig, J = np.empty((2, 2)), np.empty((2, 2))
    for i, state in enumerate(x):
        p, q, w = state[0:2], state[2:4], state[4:6]
        angles_one(q, trig)
        affine_one(A, c_, p, q, trig, W, gp, gq)
        law(p, q, w, gains, beta, trig, W, gp, gq, J, out)
        one[i] = out[2:4]
    batch = c.evaluate(x[:, 0:2], x[:, 2:4], x[:, 4:6]).G  # parallel from PARALLEL_FROM on
    assert (len(x) >= PARALLEL_FROM) == (n == 4000)
    for G in (one, batch):
        np.testing.assert_allclose(G, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    np.testing.assert_array_equal(one, batch)


def test_G2_as_printed_without_squares_differs_from_the_derivative(scenario1: Scenario) -> None:
    """The slip is real: the printed beta/W (no square) is not dV/dtheta2."""
    c = scenario1.controller()
    x = random_states(c, 50, seed=3)
    G = c.evaluate(x[:, 0:2], x[:, 2:4], x[:, 4:6]).G
    F = 0.5 * np.sum((x[:, 0:2] - (4.0, 4.0)) ** 2, axis=1)
    W1, W2 = np.abs(x[:, 3]), math.pi - np.abs(x[:, 3])
    printed_fix = F * np.sign(x[:, 3]) * ((0.01 / W1 - 0.01 / W2) - (0.01 / W1**2 - 0.01 / W2**2))
    assert np.max(np.abs(printed_fix)) > 1e-3 * np.max(np.abs(G[:, 1]))


@pytest.mark.parametrize("name", ["scenario1", "scenario2"])
def test_dV_dt_along_the_closed_loop_is_minus_alpha_w_squared(
    name: str, scenario1: Scenario, scenario2: Scenario
) -> None:
    """Finite differences of V along f equal -alpha1 w1^2 - alpha2 w2^2 (rtol 1e-6)."""
    scenario = scenario1 if name == "scenario1" else scenario2
    c = scenario.controller()
    # Central differences need the barriers' curvature bounded: keep W_i > 0.05.
    x = random_states(c, 200, seed=4, keep_off=0.05)
    f = closed_loop_rhs(c, x)
    h = 1e-6

    def V(states: np.ndarray) -> np.ndarray:
        return c.evaluate(states[:, 0:2], states[:, 2:4], states[:, 4:6]).V

    dV = (V(x + h * f) - V(x - h * f)) / (2 * h)
    expected = -c.gains.alpha[0] * x[:, 4] ** 2 - c.gains.alpha[1] * x[:, 5] ** 2
    np.testing.assert_allclose(dV, expected, rtol=1e-6, atol=1e-6 * np.abs(expected).max())


@pytest.mark.parametrize("margins", [Margins(), Margins(0.025, 0.025, 0.0417)])
def test_each_avoidance_gradient_matches_finite_differences(margins: Margins) -> None:
    """dW/dp and dW/dq of W1..W10 match central differences at random states."""
    rng = np.random.default_rng(5)
    p = rng.uniform(0.2, 3.0, (100, 2))
    q = np.stack((rng.uniform(0.1, 1.4, 100), rng.uniform(-3.0, -0.1, 100)), -1)
    h = 1e-6
    for f in paper_avoidance_functions(GEOMETRY, RECTANGLE, margins).values():
        value = f.evaluate(p, q)
        for j in range(2):
            e = np.zeros(2)
            e[j] = h
            fd_p = (f.evaluate(p + e, q).value - f.evaluate(p - e, q).value) / (2 * h)
            fd_q = (f.evaluate(p, q + e).value - f.evaluate(p, q - e).value) / (2 * h)
            np.testing.assert_allclose(value.grad_p[..., j], fd_p, atol=1e-8, err_msg=f.name)
            np.testing.assert_allclose(value.grad_q[..., j], fd_q, atol=1e-8, err_msg=f.name)


def test_jacobian_matches_finite_differences_of_forward_kinematics() -> None:
    """J(FK(q), q) is dFK/dq."""
    rng = np.random.default_rng(6)
    q = rng.uniform(-math.pi, math.pi, (100, 2))
    J = end_effector_jacobian(GEOMETRY, forward_kinematics(GEOMETRY, q), q)
    h = 1e-6
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        fd = (forward_kinematics(GEOMETRY, q + e) - forward_kinematics(GEOMETRY, q - e)) / (2 * h)
        np.testing.assert_allclose(J[..., j], fd, atol=1e-8)


def test_a_batch_gives_the_same_control_as_one_state_at_a_time(scenario2: Scenario) -> None:
    """The batch axis changes nothing: row i of a batch equals state i alone."""
    c = scenario2.controller()
    x = random_states(c, 20, seed=7)
    batch = c.evaluate(x[:, 0:2], x[:, 2:4], x[:, 4:6])
    for i in range(len(x)):
        one = c.evaluate(x[i, 0:2], x[i, 2:4], x[i, 4:6])
        np.testing.assert_allclose(one.u, batch.u[i], rtol=1e-14)
        np.testing.assert_allclose(one.V, batch.V[i], rtol=1e-14)


class CircleAroundPoint:
    """A user's own obstacle: the end-effector keeps out of a disc (not an affine W)."""

    name = "disc"
    description = "end-effector outside a disc of radius 0.5 at (1, 4)"

    def evaluate(self, p: np.ndarray, q: np.ndarray, t: float = 0.0) -> AvoidanceValue:
        d = p - (1.0, 4.0)
        value = np.einsum("...i,...i->...", d, d) - 0.25
        return AvoidanceValue(
            value[..., None], (2 * d)[..., None, :], np.zeros_like(q)[..., None, :]
        )


def test_a_user_defined_avoidance_function_keeps_dV_dt_exact() -> None:
    """Any W with a gradient gives dV/dt = -alpha w^2, the paper's functions mixed in."""
    from controller.avoidance import AvoidanceFunction

    disc = type("Disc", (CircleAroundPoint, AvoidanceFunction), {})()
    walls = paper_avoidance_functions(GEOMETRY, RECTANGLE)
    terms = (
        AvoidanceTerm(walls["singular_zero"], 1.0),
        AvoidanceTerm(disc, 0.5),
        AvoidanceTerm(walls["ee_roof"], 1.0),
    )
    c = LyapunovController(GEOMETRY, Target(2.2, 5.2), Gains((10.0, 20.0)), terms)
    x = random_states(c, 100, seed=8, keep_off=0.05)
    f = closed_loop_rhs(c, x)
    h = 1e-6

    def V(s: np.ndarray) -> np.ndarray:
        return c.evaluate(s[:, 0:2], s[:, 2:4], s[:, 4:6]).V

    dV = (V(x + h * f) - V(x - h * f)) / (2 * h)
    expected = -10.0 * x[:, 4] ** 2 - 20.0 * x[:, 5] ** 2
    np.testing.assert_allclose(dV, expected, rtol=1e-6, atol=1e-6 * np.abs(expected).max())
    W = c.evaluate(x[:, 0:2], x[:, 2:4], x[:, 4:6]).W
    np.testing.assert_allclose(W[:, 1], np.sum((x[:, 0:2] - (1, 4)) ** 2, axis=1) - 0.25)


@pytest.mark.parametrize(
    "make",
    [
        lambda: ArmGeometry((0.0, 3.0)),
        lambda: ArmGeometry((3.0, float("nan"))),
        lambda: Gains((-1.0, 1.0)),
        lambda: Gains((1.0, float("inf"))),
        lambda: Rectangle(3.2, 0.0),
        lambda: Target(float("nan"), 1.0),
        lambda: Margins(-0.1),
        lambda: AvoidanceTerm(paper_avoidance_functions(GEOMETRY, None)["singular_pi"], 0.0),
    ],
)
def test_parameters_outside_their_range_are_refused(make: object) -> None:
    """Parameter objects validate on construction."""
    with pytest.raises(ParameterError):
        make()  # type: ignore[operator]
