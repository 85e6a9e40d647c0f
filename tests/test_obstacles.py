"""Discs as avoidance functions (`controller.obstacles`) and their paths
(`controller.paths`): W, dW/dq and dW/dt against a closed form written here and its
central differences, for two and three links and every case of the nearest point."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller import (
    ArmGeometry,
    AvoidanceTerm,
    Gains,
    LyapunovController,
    Target,
    paper_avoidance_functions,
)
from controller.obstacles import Disc, ObstacleAvoidance, obstacle_avoidance_functions
from controller.paths import Drift, Fixed, Orbit, Path
from helpers import arm_points, segment_distance
from sim.integrate.kinematic import closed_loop_rhs

H = 1e-6  # central-difference step [rad or s]
ARMS = {2: ArmGeometry((3.0, 3.0)), 3: ArmGeometry((2.0, 2.0, 2.0))}
MARGIN = 0.03  # r + delta [m]
PATHS: dict[str, Path] = {
    "drift": Drift((0.5, 4.5), (0.15, -0.05)),
    "orbit": Orbit.through((1.0, 2.5), (1.5, 2.0), 4.0),
}


def closed_form_W(
    lengths: tuple[float, ...], link: int, q: np.ndarray, c: np.ndarray, radius: float
) -> np.ndarray:
    """1/2 (dist^2 - radius^2), dist from c to link `link` (from 1)."""
    x = arm_points(lengths, q)
    return 0.5 * (segment_distance(x[..., link - 1, :], x[..., link, :], c) ** 2 - radius**2)


def placed(
    rng: np.random.Generator, lengths: tuple[float, ...], link: int, q: np.ndarray, case: str
) -> tuple[float, float]:
    """A centre whose nearest point of the link is inside it or clamped at one end: the
    segment parameter drawn in (0.1, 0.9), (-1, -0.1) or (1.1, 2), off the axis by up to
    1 m either side."""
    x = arm_points(lengths, q)
    a, d = x[link - 1], x[link] - x[link - 1]
    s = {
        "inside": (0.1, 0.9),
        "clamped at the start": (-1.0, -0.1),
        "clamped at the end": (1.1, 2.0),
    }[case]
    off = rng.choice((-1.0, 1.0)) * rng.uniform(0.1, 1.0)
    c = a + rng.uniform(*s) * d + off * np.array((-d[1], d[0])) / np.hypot(*d)
    return float(c[0]), float(c[1])


@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("case", ["inside", "clamped at the start", "clamped at the end"])
def test_a_fixed_discs_W_and_its_gradient_are_the_closed_forms_and_their_differences(
    n: int, case: str
) -> None:
    """For each link, 20 random angles and a disc placed so that the nearest point is
    `case`: W to 1e-12 of 1/2 (dist^2 - (R + m)^2) with dist from the test's own
    segment distance, its sign that of dist - (R + m) (both signs drawn), dW/dq to
    1e-7 of central differences of that closed form, dW/dp zero, dW/dt zero."""
    geometry, rng = ARMS[n], np.random.default_rng(23 + n)
    lengths = geometry.lengths
    signs = set()
    for link in range(1, n + 1):
        for _ in range(20):
            q = rng.uniform(-math.pi, math.pi, n)
            centre = placed(rng, lengths, link, q, case)
            x = arm_points(lengths, q)
            dist = float(segment_distance(x[link - 1], x[link], np.array(centre)))
            radius = dist * rng.uniform(0.5, 1.5) - MARGIN  # inside or outside R + m
            if radius <= 0.0:
                radius = dist + 0.1
            disc = Disc.fixed("pillar", centre, radius)
            f = obstacle_avoidance_functions(geometry, [disc], MARGIN)[f"pillar_link{link}"]
            value = f.evaluate(x[-1], q, 1.7)
            W = float(value.value[0])
            R = radius + MARGIN
            assert W == pytest.approx(0.5 * (dist**2 - R**2), rel=0, abs=1e-12)
            assert np.sign(W) == np.sign(dist - R) != 0
            signs.add(np.sign(W))
            numeric = [
                (
                    closed_form_W(lengths, link, q + H * e, np.array(centre), R)
                    - closed_form_W(lengths, link, q - H * e, np.array(centre), R)
                )
                / (2 * H)
                for e in np.eye(n)
            ]
            np.testing.assert_allclose(value.grad_q[0], numeric, rtol=0, atol=1e-7)
            assert np.all(value.grad_q[0, link:] == 0.0)  # joints beyond the link
            assert np.all(value.grad_p == 0.0)
            assert f.rate(q, 1.7)[0] == 0.0
    assert signs == {-1.0, 1.0}


def test_the_functions_are_named_by_disc_and_link_for_every_link_of_three() -> None:
    """Two discs on a three-link arm: six functions, disc by disc, link 1 first."""
    discs = [Disc.fixed("pillar", (1.0, 2.0), 0.2), Disc("drone", 0.1, PATHS["drift"])]
    functions = obstacle_avoidance_functions(ARMS[3], discs, MARGIN)
    assert list(functions) == [f"{d}_link{k}" for d in ("pillar", "drone") for k in (1, 2, 3)]
    assert [f.link for f in functions.values()] == [1, 2, 3] * 2
    assert not functions["pillar_link2"].moving and functions["drone_link3"].moving


@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("kind", list(PATHS))
def test_a_moving_discs_rate_is_the_difference_of_W_in_time(n: int, kind: str) -> None:
    """300 random angles and times in [0, 10] s: dW/dt at fixed q to 1e-7 of the
    central difference of W in t, every link, and W itself the closed form at c(t);
    the draws put the nearest point inside the link and at both of its ends."""
    geometry, rng = ARMS[n], np.random.default_rng(7 * n)
    path = PATHS[kind]
    disc = Disc("drone", 0.2, path)
    q = rng.uniform(-math.pi, math.pi, (300, n))
    t = rng.uniform(0.0, 10.0, 300)
    x = arm_points(geometry.lengths, q)
    centres = path.position(t)
    for f in obstacle_avoidance_functions(geometry, [disc], MARGIN).values():
        W = f.evaluate(x[:, -1], q, t).value[:, 0]
        R = disc.radius + MARGIN
        np.testing.assert_allclose(
            W, closed_form_W(geometry.lengths, f.link, q, centres, R), rtol=0, atol=1e-12
        )
        numeric = (f.evaluate(x[:, -1], q, t + H).value - f.evaluate(x[:, -1], q, t - H).value) / (
            2 * H
        )
        rate = f.rate(q, t)
        np.testing.assert_allclose(rate, numeric, rtol=0, atol=1e-7)
        assert np.max(np.abs(rate)) > 0.01  # the disc moves relative to every link
        a, b = x[:, f.link - 1], x[:, f.link]
        s = np.sum((centres - a) * (b - a), axis=-1) / np.sum((b - a) ** 2, axis=-1)
        assert np.any(s < 0) and np.any((0 < s) & (s < 1)) and np.any(s > 1)


@pytest.mark.parametrize("kind", list(PATHS))
def test_a_paths_velocity_and_acceleration_are_the_differences_of_its_position(
    kind: str,
) -> None:
    """c' and c'' to 1e-7 of central differences of c and c', at 50 times; |c'| never
    above `speed` and reaching it; c(0) the path's start."""
    path = PATHS[kind]
    t = np.linspace(0.0, 12.0, 50)
    state = path.state(t)
    assert state.shape == (50, 3, 2)
    np.testing.assert_array_equal(path.position(t), state[:, 0])
    velocity = (path.position(t + H) - path.position(t - H)) / (2 * H)
    acceleration = (path.state(t + H)[:, 1] - path.state(t - H)[:, 1]) / (2 * H)
    np.testing.assert_allclose(state[:, 1], velocity, rtol=0, atol=1e-7)
    np.testing.assert_allclose(state[:, 2], acceleration, rtol=0, atol=1e-7)
    speeds = np.hypot(*state[:, 1].T)
    assert np.all(speeds <= path.speed * (1 + 1e-12))
    assert np.max(speeds) == pytest.approx(path.speed, rel=1e-12)
    start = (0.5, 4.5) if kind == "drift" else (1.0, 2.5)
    np.testing.assert_allclose(path.position(0.0), start, rtol=0, atol=1e-15)


def test_an_orbit_turns_anticlockwise_once_per_period() -> None:
    """Orbit.through: a quarter period later the disc is a quarter turn on, anticlockwise."""
    path = Orbit.through((2.0, 2.0), (1.0, 2.0), 8.0)
    expected = np.array([(2.0, 2.0), (1.0, 3.0), (2.0, 2.0)])
    np.testing.assert_allclose(path.position(np.array([0.0, 2.0, 8.0])), expected, atol=1e-12)
    assert Fixed((1.0, 2.0)).state(3.0).tolist() == [[1.0, 2.0], [0.0, 0.0], [0.0, 0.0]]


def test_a_disc_function_evaluated_alone_and_in_a_group_gives_the_same_numbers() -> None:
    """The group evaluator of six functions, column by column, equals each one's own."""
    geometry = ARMS[3]
    discs = [Disc.fixed("pillar", (1.0, 2.0), 0.2), Disc("drone", 0.1, PATHS["orbit"])]
    functions = list(obstacle_avoidance_functions(geometry, discs, MARGIN).values())
    rng = np.random.default_rng(5)
    q, t = rng.uniform(-3, 3, (40, 3)), rng.uniform(0, 5, 40)
    p = arm_points(geometry.lengths, q)[:, -1]
    group = ObstacleAvoidance.group_evaluator(functions)(p, q, t)
    for i, f in enumerate(functions):
        one = f.evaluate(p, q, t)
        np.testing.assert_array_equal(group.value[:, i], one.value[:, 0])
        np.testing.assert_array_equal(group.grad_q[:, i], one.grad_q[:, 0])


@pytest.mark.parametrize("n", [2, 3])
def test_along_the_closed_loop_V_changes_by_the_damping_and_the_discs_motion_alone(
    n: int,
) -> None:
    """The Lyapunov law with the arm's singularity functions and a fixed, a drifting and
    an orbiting disc: at 50 random states and times, dV/dt along system (4), a central
    difference of V(x(t), t), equals -sum alpha_k w_k^2 - F sum beta_i / W_i^2 dW_i/dt
    (the discs' rates; the affine functions' are zero) to 1e-6 relative; the second
    term is not zero (the discs move)."""
    geometry = ARMS[n]
    discs = [
        Disc.fixed("pillar", (1.0, 3.0), 0.3),
        Disc("drone", 0.2, PATHS["drift"]),
        Disc("bird", 0.1, PATHS["orbit"]),
    ]
    singular = list(paper_avoidance_functions(geometry, None).values())
    functions = list(obstacle_avoidance_functions(geometry, discs, MARGIN).values())
    betas = np.linspace(0.5, 1.5, len(singular) + len(functions))
    terms = tuple(AvoidanceTerm(f, b) for f, b in zip([*singular, *functions], betas, strict=True))
    alpha = np.array([10.0 + 5.0 * k for k in range(n)])
    target = Target(2.2, 2.5)
    law = LyapunovController(geometry, target, Gains(tuple(alpha)), terms)
    assert law.compiled_table() is not None
    rng = np.random.default_rng(11 + n)
    checked, moving = 0, 0.0
    while checked < 50:
        q, w, t = rng.uniform(-3, 3, n), rng.uniform(-1, 1, n), rng.uniform(0, 10)
        p = arm_points(geometry.lengths, q)[-1] + rng.uniform(-0.01, 0.01, 2)
        x = np.concatenate((p, q, w))
        W = law.avoidance_values(p, q, t)
        if np.min(W) < 0.05:
            continue
        f = closed_loop_rhs(law, x, t)
        h = 1e-6

        def V(x: np.ndarray, t: float) -> float:
            return float(law.evaluate(x[:2], x[2 : 2 + n], x[2 + n :], t).V)

        numeric = (V(x + h * f, t + h) - V(x - h * f, t - h)) / (2 * h)
        rates = np.array([0.0] * len(singular) + [float(g.rate(q, t)[0]) for g in functions])
        F = 0.5 * float(np.sum((p - (target.x, target.y)) ** 2))
        time_term = -F * float(np.sum(betas / W**2 * rates))
        expected = -float(np.sum(alpha * w**2)) + time_term
        assert numeric == pytest.approx(expected, rel=1e-6, abs=1e-8)
        checked, moving = checked + 1, max(moving, abs(time_term))
    assert moving > 1e-3


def test_a_law_whose_only_avoidance_functions_are_discs_can_be_built() -> None:
    """An open space whose singularity functions are left out (`without`) has discs
    alone: the law is still a compiled table of no affine rows and the discs' rows."""
    geometry = ARMS[2]
    discs = [Disc.fixed("pillar", (1.0, 3.0), 0.3)]
    terms = tuple(
        AvoidanceTerm(f, 1.0) for f in obstacle_avoidance_functions(geometry, discs).values()
    )
    law = LyapunovController(geometry, Target(2.2, 2.5), Gains((10.0, 10.0)), terms)
    table = law.compiled_table()
    assert table is not None and table.A.shape == (0, 8) and table.Ob.shape == (2, 16)
