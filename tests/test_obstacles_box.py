"""The box's avoidance function of a link (controller/obstacles/box.py): its value against
the formula and a brute-force minimum, its gradient, rate and curvature against finite
differences on arms of 2, 3 and 5 links and boxes fixed, moving and spinning (a link
parallel to a face included), and what the sign of W says about the link."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numba
import numpy as np
import pytest
from numba import types

from controller.compiled import angles_one, ends_one
from controller.obstacles.box import (
    BOX_A,
    BOX_ANGLE,
    BOX_B,
    BOX_COLUMNS,
    BOX_COS,
    BOX_LINK,
    BOX_PATH,
    BOX_SIN,
    BOX_SPIN,
    box_curvature,
    box_value,
)
from controller.obstacles.superellipse import FACE_LEVEL

MOTIONS = ("fixed", "moving", "spinning")
ARMS = (2, 3, 5)
STATES = 30  # per arm and motion, each with W > 0.05 and off the switching set
SWITCH = 0.02  # the least |cos| of grad G and the link at either end (off the switch)


def _row(
    k: int, A: float, B: float, angle: float, spin: float, path: tuple[float, ...]
) -> np.ndarray:
    """A box's row (16,): link k (from 0), A, B [m], theta_0 [rad], spin [rad/s], path,
    cos and sin of theta_0."""
    row = np.zeros(16)
    row[BOX_LINK], row[BOX_A], row[BOX_B] = k, A, B
    row[BOX_ANGLE], row[BOX_SPIN] = angle, spin
    row[BOX_PATH : BOX_PATH + 7] = path
    row[BOX_COS], row[BOX_SIN] = math.cos(angle), math.sin(angle)
    return row


def _placed(
    rng: np.random.Generator,
    motion: str,
    k: int,
    A: float,
    B: float,
    centre: np.ndarray,
    angle: float,
    t: float,
) -> np.ndarray:
    """A box of the motion whose centre is at `centre` and angle `angle` at time t."""
    if motion == "fixed":
        return _row(k, A, B, angle, 0.0, (centre[0], centre[1], 0.0, 0.0, 0.0, 0.0, 0.0))
    v = rng.normal(0.0, 0.3, 2)
    r, omega, phase = rng.uniform(0.05, 0.2), rng.uniform(-2.0, 2.0), rng.uniform(-3.0, 3.0)
    a = centre - v * t - r * np.array((math.cos(omega * t + phase), math.sin(omega * t + phase)))
    spin = rng.choice((-1.0, 1.0)) * rng.uniform(0.5, 2.0) if motion == "spinning" else 0.0
    return _row(k, A, B, angle - spin * t, spin, (a[0], a[1], v[0], v[1], r, omega, phase))


def _centre(row: np.ndarray, t: float) -> np.ndarray:
    """c(t), from the path's formula (`controller.paths`)."""
    ax, ay, vx, vy, r, omega, phase = row[BOX_PATH : BOX_PATH + 7]
    theta = omega * t + phase
    return np.array((ax + vx * t + r * math.cos(theta), ay + vy * t + r * math.sin(theta)))


def _frame(row: np.ndarray, t: float, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World points (..., 2) in the box's frame at time t: (X, Y)."""
    theta = row[BOX_ANGLE] + row[BOX_SPIN] * t
    d = np.asarray(points) - _centre(row, t)
    c, s = math.cos(theta), math.sin(theta)
    return d[..., 0] * c + d[..., 1] * s, -d[..., 0] * s + d[..., 1] * c


def _G(row: np.ndarray, t: float, points: np.ndarray) -> np.ndarray:
    """u^8 + v^8 + u^2 + v^2 at world points (..., 2)."""
    X, Y = _frame(row, t, points)
    u, v = X / row[BOX_A], Y / row[BOX_B]
    return u**8 + v**8 + u**2 + v**2


def _joints(lengths: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The shoulder and every link's far end (n + 1, 2) [m], by numpy."""
    phi = np.cumsum(q)
    steps = lengths[:, None] * np.stack((np.cos(phi), np.sin(phi)), axis=1)
    return np.vstack((np.zeros(2), np.cumsum(steps, axis=0)))


def _link(row: np.ndarray, lengths: np.ndarray, q: np.ndarray, s: np.ndarray) -> np.ndarray:
    """The points x(s) of the row's link (len(s), 2)."""
    x = _joints(lengths, q)
    k = int(row[BOX_LINK])
    return x[k] + np.asarray(s)[:, None] * (x[k + 1] - x[k])


def _value(
    row: np.ndarray, lengths: np.ndarray, q: np.ndarray, t: float
) -> tuple[float, np.ndarray, float]:
    """W, dW/dq and dW/dt by the compiled function."""
    trig, ends = np.empty((len(q), 2)), np.empty((len(q), 2))
    angles_one(q, trig)
    ends_one(lengths, trig, ends)
    gq, rate = np.empty(len(q)), np.empty(1)
    W = box_value(row, lengths, ends, t, gq, rate)
    return W, gq, float(rate[0])


def _W(row: np.ndarray, lengths: np.ndarray, q: np.ndarray, t: float) -> float:
    return _value(row, lengths, q, t)[0]


def _curvature(
    row: np.ndarray, lengths: np.ndarray, q: np.ndarray, w: np.ndarray, t: float
) -> float:
    trig, ends = np.empty((len(q), 2)), np.empty((len(q), 2))
    angles_one(q, trig)
    ends_one(lengths, trig, ends)
    return box_curvature(row, lengths, q, w, t, trig, ends)


def _case(row: np.ndarray, lengths: np.ndarray, q: np.ndarray, t: float) -> str | None:
    """Where s* lies, "start", "inside" or "end", from the signs of phi' at the link's two
    ends (numpy); None within `SWITCH` (|cos| of grad G and the link) of a switch."""
    X, Y = _frame(row, t, _link(row, lengths, q, np.array((0.0, 1.0))))
    A, B = row[BOX_A], row[BOX_B]
    gX, gY = (8 * (X / A) ** 7 + 2 * X / A) / A, (8 * (Y / B) ** 7 + 2 * Y / B) / B
    dX, dY = X[1] - X[0], Y[1] - Y[0]
    slope = (gX * dX + gY * dY) / (np.hypot(gX, gY) * math.hypot(dX, dY))
    if np.any(np.abs(slope) < SWITCH):
        return None
    return "start" if slope[0] > 0 else "end" if slope[1] < 0 else "inside"


@dataclass(frozen=True)
class State:
    row: np.ndarray
    lengths: np.ndarray
    q: np.ndarray
    w: np.ndarray
    t: float
    case: str


@functools.cache
def _states(n: int, motion: str) -> tuple[State, ...]:
    """`STATES` seeded states of an n-link arm and a box near a random link, with
    0.05 < W < 3 and s* clearly inside the link or at one of its ends."""
    rng = np.random.default_rng(1000 * n + MOTIONS.index(motion))
    states: list[State] = []
    while len(states) < STATES:
        lengths = rng.uniform(0.2, 0.6, n)
        q, w, t = rng.uniform(-math.pi, math.pi, n), rng.normal(0.0, 2.0, n), rng.uniform(0, 3)
        k = int(rng.integers(n))
        A, B = rng.uniform(0.03, 0.15, 2)
        near = _link(_row(k, 1, 1, 0, 0, (0,) * 7), lengths, q, rng.uniform(-0.3, 1.3, 1))[0]
        centre = near + rng.normal(0.0, 0.15, 2)
        row = _placed(rng, motion, k, A, B, centre, rng.uniform(-math.pi, math.pi), t)
        case = _case(row, lengths, q, t)
        if case is not None and 0.05 < _W(row, lengths, q, t) < 3.0:
            states.append(State(row, lengths, q, w, t, case))
    return tuple(states)


def _parallel(
    motion: str, angle: float, gap: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """A 2-link arm (0.5, 0.4) whose second link lies `gap` [m] above the middle of the
    inflated top face of a box (A, B = 0.1, 0.05), parallel to it, the whole rotated by
    `angle`, at t = 0.7: row, lengths, q, t."""
    rng = np.random.default_rng(7)
    t = 0.7
    c, s = math.cos(angle), math.sin(angle)
    centre = np.array(((c, -s), (s, c))) @ np.array((0.2, 0.5 - 0.05 - gap))
    row = _placed(rng, motion, 1, 0.1, 0.05, centre, angle, t)
    return row, np.array((0.5, 0.4)), np.array((math.pi / 2 + angle, -math.pi / 2)), t


def _check_derivatives(
    row: np.ndarray, lengths: np.ndarray, q: np.ndarray, w: np.ndarray, t: float
) -> None:
    """dW/dq and dW/dt against central differences (step 1e-6; rtol 1e-6, atol 1e-6 of
    the gradient's size, at least 1e-6) and c_h against the second difference of
    tau -> W(q + tau w, t + tau) (steps 2e-4 and 1e-4 extrapolated; rtol 1e-4, atol 1e-4
    of max(|c_h|, 1))."""
    W, gq, rate = _value(row, lengths, q, t)
    h = 1e-6
    fd = np.array(
        [
            (_W(row, lengths, q + h * e, t) - _W(row, lengths, q - h * e, t)) / (2 * h)
            for e in np.eye(len(q))
        ]
    )
    np.testing.assert_allclose(gq, fd, rtol=1e-6, atol=1e-6 * max(np.abs(gq).max(), 1.0))
    fd_t = (_W(row, lengths, q, t + h) - _W(row, lengths, q, t - h)) / (2 * h)
    np.testing.assert_allclose(rate, fd_t, rtol=1e-6, atol=1e-6 * max(abs(rate), 1.0))

    def second(H: float) -> float:
        plus, minus = _W(row, lengths, q + H * w, t + H), _W(row, lengths, q - H * w, t - H)
        return (plus - 2 * W + minus) / H**2

    # Richardson's extrapolation of steps 2e-4 and 1e-4: an error O(step^4), where the
    # step's own O(step^2) reaches 1e-4 of c_h at the fast parallel poses.
    fd_tt = (4 * second(1e-4) - second(2e-4)) / 3
    c = _curvature(row, lengths, q, w, t)
    np.testing.assert_allclose(c, fd_tt, rtol=1e-4, atol=1e-4 * max(abs(c), 1.0))


def test_the_box_functions_compile_at_the_obstacle_kinds_signatures() -> None:
    """value: float64(row, lengths, ends, t, gq, rate); curvature: float64(row, lengths,
    q, w, t, trig, ends), C-contiguous arrays; the row's columns fit 16."""
    V, M, F = types.float64[::1], types.float64[:, ::1], types.float64
    for function, signature in (
        (box_value, F(V, V, M, F, V, V)),
        (box_curvature, F(V, V, V, V, F, M, M)),
    ):
        function.compile(signature)
        assert any(
            compiled.args == signature.args and compiled.return_type == F
            for compiled in function.nopython_signatures
        )
    assert len({BOX_LINK, BOX_A, BOX_B, BOX_ANGLE, BOX_SPIN, BOX_PATH, BOX_COS, BOX_SIN}) == 8
    assert BOX_LINK == 1 and BOX_PATH + 7 == BOX_COS and BOX_SIN + 1 == BOX_COLUMNS <= 16
    assert isinstance(box_value, numba.core.registry.CPUDispatcher)


@pytest.mark.parametrize("motion", MOTIONS)
def test_the_box_gradient_rate_and_curvature_are_the_finite_differences_of_its_value(
    motion: str,
) -> None:
    """At `STATES` seeded states of each arm (2, 3, 5 links), the box near a random link
    with 0.05 < W < 3: dW/dq and dW/dt are W's central differences and c_h its second
    difference along (q + tau w, t + tau) (`_check_derivatives`), with s* inside the link
    and at either end (each at least 5 times over the three arms; states within
    `SWITCH` of a switch are not drawn, where the step would cross it)."""
    cases = {"start": 0, "inside": 0, "end": 0}
    for n in ARMS:
        for state in _states(n, motion):
            _check_derivatives(state.row, state.lengths, state.q, state.w, state.t)
            cases[state.case] += 1
    assert sum(cases.values()) == len(ARMS) * STATES
    assert min(cases.values()) >= 5, cases


@pytest.mark.parametrize("motion", MOTIONS)
@pytest.mark.parametrize("angle", [0.0, 0.7, -2.1])
def test_a_link_parallel_to_a_face_has_the_formula_value_and_finite_difference_derivatives(
    angle: float, motion: str
) -> None:
    """A link exactly parallel to the top face, 0.03 m above the middle of the inflated
    face, the box at angle 0 and rotated with the link: W is ((v^8 + v^2)/4)^(1/8) - 1
    with v = (B + 0.03) / B (s* the link's middle), and the derivatives pass the
    finite-difference checks at 5 rates each (the case where a flat-faced distance has
    a segment of nearest points and no gradient)."""
    row, lengths, q, t = _parallel(motion, angle, 0.03)
    v = (0.05 + 0.03) / 0.05
    assert _W(row, lengths, q, t) == pytest.approx(((v**8 + v**2) / 4) ** 0.125 - 1, rel=1e-13)
    assert _case(row, lengths, q, t) == "inside"
    rng = np.random.default_rng(3)
    for _ in range(5):
        _check_derivatives(row, lengths, q, rng.normal(0.0, 2.0, 2), t)


@pytest.mark.parametrize("axis", [0, 1])
def test_a_link_pointing_at_a_face_has_the_formula_value_of_its_end(axis: int) -> None:
    """A link along a face's axis, its end d beyond the inflated face: W =
    ((u^8 + u^2)/4)^(1/8) - 1, u = (A + d) / A (or B), at d = 0.01, 0.1, 0.5 m; and 0 at
    u = `FACE_LEVEL`, the root of u^8 + u^2 = 4."""
    half = (0.12, 0.07)
    for u in (*((half[axis] + d) / half[axis] for d in (0.01, 0.1, 0.5)), FACE_LEVEL):
        # A 2-link arm along the x axis: link 2 from x = 0.3 to 0.7; the box beyond it.
        lengths, q = np.array((0.3, 0.4)), np.zeros(2)
        centre = (0.7 + u * half[axis], 0.0)
        row = _row(1, *half, -math.pi / 2 * axis, 0.0, (*centre, 0.0, 0.0, 0.0, 0.0, 0.0))
        expected = ((u**8 + u**2) / 4) ** 0.125 - 1
        assert _W(row, lengths, q, 0.0) == pytest.approx(expected, rel=1e-13, abs=1e-15)
    assert FACE_LEVEL**8 + FACE_LEVEL**2 == pytest.approx(4.0, rel=1e-15)


def test_the_compiled_minimum_is_the_brute_force_minimum_and_no_larger() -> None:
    """At 90 seeded poses (2, 3, 5 links, all motions, W of either sign), G* = 4 (W + 1)^8
    is within 1e-9 of the least of G over 10001 points of the link refined by 10001
    more about the best, by numpy, and not above it beyond rounding (1e-13); the
    same call gives the same W, gradient and rate every time."""
    rng = np.random.default_rng(11)
    grid = np.linspace(0.0, 1.0, 10001)
    for i in range(90):
        n, motion = ARMS[i % 3], MOTIONS[(i // 3) % 3]
        lengths, q, t = rng.uniform(0.2, 0.6, n), rng.uniform(-math.pi, math.pi, n), 1.3
        k = int(rng.integers(n))
        near = _link(_row(k, 1, 1, 0, 0, (0,) * 7), lengths, q, rng.uniform(-0.3, 1.3, 1))[0]
        centre = near + rng.normal(0.0, 0.2, 2)
        A, B = rng.uniform(0.03, 0.15, 2)
        row = _placed(rng, motion, k, A, B, centre, rng.uniform(-math.pi, math.pi), t)
        G = _G(row, t, _link(row, lengths, q, grid))
        best = int(np.argmin(G))
        fine = np.linspace(grid[max(best - 1, 0)], grid[min(best + 1, 10000)], 10001)
        brute = min(G[best], np.min(_G(row, t, _link(row, lengths, q, fine))))
        W, gq, rate = _value(row, lengths, q, t)
        compiled = 4 * (W + 1) ** 8
        assert compiled <= brute * (1 + 1e-13)
        assert compiled == pytest.approx(brute, rel=1e-9)
        again = _value(row, lengths, q, t)
        assert again[0] == W and np.array_equal(again[1], gq) and again[2] == rate


def test_a_positive_w_keeps_the_whole_link_axis_off_the_inflated_box() -> None:
    """At 3000 seeded poses (2, 3, 5 links, all motions): where W > 0 (at least 1000 of
    them), each of 401 points along the link has |X| > A or |Y| > B in the box's frame;
    where a point lies in the inflated box (at least 300), W <= 0."""
    rng = np.random.default_rng(5)
    s = np.linspace(0.0, 1.0, 401)
    outside = inside = 0
    for i in range(3000):
        n, motion = ARMS[i % 3], MOTIONS[(i // 3) % 3]
        lengths, q, t = rng.uniform(0.2, 0.6, n), rng.uniform(-math.pi, math.pi, n), 0.4
        k = int(rng.integers(n))
        near = _link(_row(k, 1, 1, 0, 0, (0,) * 7), lengths, q, rng.uniform(-0.2, 1.2, 1))[0]
        A, B = rng.uniform(0.03, 0.2, 2)
        centre = near + rng.normal(0.0, 0.15, 2)
        row = _placed(rng, motion, k, A, B, centre, rng.uniform(-math.pi, math.pi), t)
        X, Y = _frame(row, t, _link(row, lengths, q, s))
        hits = (np.abs(X) <= A) & (np.abs(Y) <= B)
        W = _W(row, lengths, q, t)
        if W > 0:
            outside += 1
            assert not np.any(hits)
        if np.any(hits):
            inside += 1
            assert W <= 0
    assert outside >= 1000 and inside >= 300, (outside, inside)


def test_a_link_through_the_box_has_a_negative_w_and_through_its_centre_about_minus_one() -> None:
    """At 60 seeded poses, a box centred on a point of the link inside it (s in [0.1,
    0.9]): W < -0.99 (-1 up to the minimiser's rounding, G* ~ 1e-30 under the eighth
    root); with the centre offset inside the box by up to 0.9 A, 0.9 B in its own
    frame, W < 0."""
    rng = np.random.default_rng(9)
    for i in range(60):
        n, motion = ARMS[i % 3], MOTIONS[(i // 3) % 3]
        lengths, q, t = rng.uniform(0.2, 0.6, n), rng.uniform(-math.pi, math.pi, n), 2.0
        k = int(rng.integers(n))
        point = _link(_row(k, 1, 1, 0, 0, (0,) * 7), lengths, q, rng.uniform(0.1, 0.9, 1))[0]
        A, B = rng.uniform(0.03, 0.2, 2)
        angle = rng.uniform(-math.pi, math.pi)
        row = _placed(rng, motion, k, A, B, point, angle, t)
        assert _W(row, lengths, q, t) < -0.99
        X, Y = rng.uniform(-0.9, 0.9) * A, rng.uniform(-0.9, 0.9) * B
        c, s = math.cos(angle), math.sin(angle)
        centre = point - np.array((c * X - s * Y, s * X + c * Y))  # the point at (X, Y)
        row = _placed(rng, motion, k, A, B, centre, angle, t)
        assert _W(row, lengths, q, t) < 0
