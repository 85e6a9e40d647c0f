"""The search for s*, the point of a link where the box's gauge is least
(controller/obstacles/superellipse.py): its answer against bisection on the sign of
phi' carried to the last bit, and the bracket it starts from."""

from __future__ import annotations

import numpy as np
import pytest

from controller.obstacles.superellipse import _octic_start, nearest


def _poses(
    count: int, seed: int, half: tuple[float, float] = (0.02, 1.0), tilted: bool = False
) -> np.ndarray:
    """Links (u0, v0, du, dv) in units of the inflated half-sizes (count, 4), the
    half-sizes in `half` [m], each link 0.2 to 3 m long and starting anywhere from 1.2
    lengths before its nearest point to the centre to 0.2 after it.

    Plain: half of them passing within three half-sizes of the centre, half within
    thirty, every seventh parallel to a face. `tilted`: each turned from a face's
    direction by 1e-12 to 0.1 rad (log-uniform) and passing 1.5 to 5 half-sizes off
    the centre, beside that face, where the octic part is large and nearly flat along
    the link."""
    rng = np.random.default_rng(seed)
    A, B = rng.uniform(*half, (2, count))
    length = rng.uniform(0.2, 3.0, count)
    if tilted:
        face = rng.integers(0, 4, count) * np.pi / 2
        angle = face + rng.choice([-1.0, 1.0], count) * 10 ** rng.uniform(-12, -1, count)
        across = np.where(face % np.pi == 0, B, A)  # the half-size across the face
        dist = rng.uniform(1.5, 5.0, count) * across
    else:
        angle = rng.uniform(0.0, 2 * np.pi, count)
        parallel = np.arange(count) % 7 == 0
        angle[parallel] = rng.integers(0, 4, parallel.sum()) * np.pi / 2
        reach = np.where(np.arange(count) % 2 == 1, 3.0, 30.0)
        dist = rng.uniform(0.0, 1.0, count) * reach * np.maximum(A, B)
    ux, uy = np.cos(angle), np.sin(angle)
    back = rng.uniform(-1.2, 0.2, count) * length
    x0, y0 = -uy * dist + ux * back, ux * dist + uy * back
    return np.stack((x0 / A, y0 / B, ux * length / A, uy * length / B), axis=1)


def _slope(poses: np.ndarray, s: np.ndarray) -> np.ndarray:
    u0, v0, du, dv = poses.T
    u, v = u0 + s * du, v0 + s * dv
    return du * (8 * u**7 + 2 * u) + dv * (8 * v**7 + 2 * v)


def _bisection(poses: np.ndarray) -> np.ndarray:
    """s* by halving [0, 1] on the sign of phi' until the halves stop changing."""
    lo, hi = np.zeros(len(poses)), np.ones(len(poses))
    at_start, at_end = _slope(poses, lo) >= 0, _slope(poses, hi) <= 0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        below = _slope(poses, mid) < 0
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    return np.where(at_start, 0.0, np.where(at_end, 1.0, 0.5 * (lo + hi)))


def _rounding_width(poses: np.ndarray, s: np.ndarray) -> np.ndarray:
    """How far the rounding of phi' can move its root from s: the module's bound on
    that rounding (`superellipse._slope`) over phi''."""
    u0, v0, du, dv = poses.T
    u, v = u0 + s * du, v0 + s * dv
    hu, hv = 56 * u**6 + 2, 56 * v**6 + 2
    terms = np.abs((8 * u**6 + 2) * u * du) + np.abs((8 * v**6 + 2) * v * dv)
    terms += hu * np.abs(du) * (np.abs(u0) + np.abs(u)) + hv * np.abs(dv) * (
        np.abs(v0) + np.abs(v)
    )
    return 4 * np.finfo(float).eps * terms / (hu * du**2 + hv * dv**2)


POSES = {  # the poses of each test: (seed, half-sizes [m], tilted)
    "plain": (5, (0.02, 1.0), False),
    "beside a face, nearly parallel": (6, (0.02, 1.0), True),
    "tiny boxes, du and dv up to 1e6": (7, (1e-6, 1e-5), False),
}


@pytest.mark.parametrize("kind", POSES)
def test_the_search_lands_within_the_rounding_of_the_slope_of_bisection_to_the_last_bit(
    kind: str,
) -> None:
    """Over 4000 seeded links of each kind, s* (inside the link and at its ends: at
    least 400 of each) lies in [0, 1], within twice the width that the rounding of phi'
    leaves its root, plus 1e-15, of bisection's answer."""
    seed, half, tilted = POSES[kind]
    poses = _poses(4000, seed, half, tilted)
    found = np.array([nearest(*pose) for pose in poses])
    exact = _bisection(poses)
    inside = (exact > 0) & (exact < 1)
    assert inside.sum() >= 400 and (~inside).sum() >= 400
    assert np.all((found >= 0) & (found <= 1))
    assert np.all(np.abs(found - exact) <= 2 * _rounding_width(poses, exact) + 1e-15)


def test_starts_rounded_past_an_end_give_that_end() -> None:
    """A link whose s_q and s_o both round just below 0 while phi'(0) rounds below 0
    (an empty bracket) gets s* = 0, not a point beyond the link."""
    pose = (-0.005356330328470852, -0.005355069427797332, -0.2958291973944753, 0.2958988531177616)
    assert _octic_start(*pose) < 0 and nearest(*pose) == 0.0


def test_s_star_lies_between_the_quadratic_and_the_octic_parts_minimisers() -> None:
    """Where s* is inside the link, it lies between s_q and s_o (the bracket the search
    starts from), up to the rounding width of phi' and of the two starts."""
    poses = np.concatenate([_poses(4000, *POSES[kind]) for kind in POSES])
    exact = _bisection(poses)
    u0, v0, du, dv = poses.T
    quadratic = -(u0 * du + v0 * dv) / (du**2 + dv**2)
    octic = np.array([_octic_start(*pose) for pose in poses])
    inside = (exact > 0) & (exact < 1)
    assert inside.sum() >= 1000
    slack = (_rounding_width(poses, exact) + 1e-14)[inside]
    low, high = np.minimum(quadratic, octic)[inside], np.maximum(quadratic, octic)[inside]
    assert np.all(low - slack <= exact[inside]) and np.all(exact[inside] <= high + slack)
