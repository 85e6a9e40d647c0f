"""The CBF law with disc barriers, fixed and moving (controller/obstacles/disc.py): the rows'
terms, the QP's use of them, and runs that keep the arm off a pillar and a moving disc."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from controller import forward_kinematics
from controller.laws.cbf import CbfFilter, CbfGains
from controller.obstacles import Disc, obstacle_avoidance_functions
from controller.params import ArmGeometry, Target
from controller.paths import Drift, Fixed, Orbit, Path
from helpers import link_distances, link_parameters
from sim import Scenario, run

PATHS: dict[str, Path] = {
    "fixed": Fixed((0.6, 0.9)),
    "drift": Drift((0.2, 1.4), (0.4, -0.3)),
    "orbit": Orbit((0.5, 0.5), 0.4, 3.0, 0.7),
}
LENGTHS = {2: (1.0, 0.8), 3: (1.0, 0.8, 0.6)}


def _filter(lengths: tuple[float, ...], discs: tuple[Disc, ...], target: Target) -> CbfFilter:
    """The CBF law of a free arm (no walls) with every link against every disc."""
    geometry, n = ArmGeometry(lengths), len(lengths)
    barriers = tuple(obstacle_avoidance_functions(geometry, discs).values())
    return CbfFilter(geometry, target, CbfGains((10.0,) * n, (30.0,) * n, 25.0, 10.0), barriers)


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("n", [2, 3])
def test_the_disc_rows_h_t_and_c_are_the_derivatives_of_h_along_the_motion(
    n: int, path: str
) -> None:
    """h along (q + tau w, t + tau) at 300 seeded states: its first central difference is
    a . w + h_t and its second c (rtol, atol 1e-5), on every link, with the nearest point
    inside the link and at either end (each case at least 20 times; rows within 0.02 of
    a switch left out, where the step would cross it); a fixed disc's h_t is 0."""
    lengths = LENGTHS[n]
    disc = Disc("disc", 0.1, PATHS[path])
    cbf = _filter(lengths, (disc,), Target(0.5, 0.5))
    rng = np.random.default_rng(n)
    eps = 1e-4
    cases = {"inside": 0, "start": 0, "end": 0}
    for _ in range(300):
        q, w, t = rng.uniform(-math.pi, math.pi, n), rng.normal(0.0, 2.0, n), rng.uniform(0, 4)

        def h(tau: float, q: np.ndarray = q, w: np.ndarray = w, t: float = t) -> np.ndarray:
            x = q + tau * w
            return cbf.barrier_rows(forward_kinematics(cbf.geometry, x), x, w, t + tau).h

        rows = cbf.barrier_rows(forward_kinematics(cbf.geometry, q), q, w, t)
        s = link_parameters(lengths, q, disc.path.position(t))
        kept = (np.abs(s) > 0.02) & (np.abs(s - 1.0) > 0.02)
        cases["inside"] += int(np.sum(kept & (s > 0) & (s < 1)))
        cases["start"] += int(np.sum(kept & (s < 0)))
        cases["end"] += int(np.sum(kept & (s > 1)))
        first = (h(eps) - h(-eps)) / (2 * eps)
        second = (h(eps) - 2 * h(0.0) + h(-eps)) / eps**2
        np.testing.assert_allclose((rows.a @ w + rows.ht)[kept], first[kept], 1e-5, 1e-5)
        np.testing.assert_allclose(rows.c[kept], second[kept], 1e-5, 1e-5)
        if path == "fixed":
            assert np.all(rows.ht == 0.0)
    assert min(cases.values()) >= 20, cases


def test_walls_and_discs_mixed_in_any_order_keep_their_order(scenario2: Scenario) -> None:
    """Scenario 2's walls with a pillar's rows put first and last: h is each function's
    own W in the filter's order, and the rows are those of the scenario's order (discs
    last) put in that order, at 20 seeded states and times."""
    scenario = dataclasses.replace(
        scenario2.with_variant("clearance"), obstacles=(Disc.fixed("pillar", (1.8, 2.5), 0.2),)
    )
    ordered = scenario.with_law("cbf").control_law()
    assert isinstance(ordered, CbfFilter)
    names = ordered.names
    moved = (names[-1], *names[:-1])  # pillar_link2 first, pillar_link1 last
    barriers = {f.name: f for f in ordered.barriers}
    mixed = CbfFilter(
        ordered.geometry, ordered.target, ordered.gains, tuple(barriers[m] for m in moved)
    )
    index = [names.index(m) for m in moved]
    rng = np.random.default_rng(5)
    for _ in range(20):
        q, w = rng.uniform(0.0, 1.5, 2), rng.normal(0.0, 2.0, 2)
        p = forward_kinematics(mixed.geometry, q)
        rows, reference = mixed.barrier_rows(p, q, w), ordered.barrier_rows(p, q, w)
        own = [float(barriers[m].evaluate(p, q).value[0]) for m in moved]
        np.testing.assert_array_equal(rows.h, own)
        np.testing.assert_array_equal(mixed.avoidance_values(p, q), own)
        for got, expected in zip(rows, reference, strict=True):
            np.testing.assert_array_equal(got, expected[index])


def test_a_moving_disc_changes_u_where_a_fixed_one_at_the_same_place_does_not() -> None:
    """The arm at rest at its target, a disc 0.25 m from link 2: fixed, the filter is
    inactive (u = u_nom = 0); at the same place at t = 1 s and coming at the link at
    1 m/s, h is the same but h_t = -0.35 and c = 1 break the row, which the QP makes
    active (a . u = g, u != u_nom)."""
    lengths, q = (1.0, 1.0), np.array([0.3, 0.6])
    p = forward_kinematics(ArmGeometry(lengths), q)
    normal = np.array([-math.sin(0.9), math.cos(0.9)])  # of link 2, at angle 0.9
    elbow, along = (
        np.array([math.cos(0.3), math.sin(0.3)]),
        np.array([math.cos(0.9), math.sin(0.9)]),
    )
    x, y = elbow + 0.5 * along + 0.35 * normal  # 0.35 m off link 2's middle
    centre = (float(x), float(y))
    fixed = Disc.fixed("disc", centre, 0.1)
    start = (centre[0] + normal[0], centre[1] + normal[1])  # at `centre` at t = 1
    moving = Disc("disc", 0.1, Drift(start, (-normal[0], -normal[1])))
    target = Target(float(p[0]), float(p[1]))
    still = _filter(lengths, (fixed,), target).solve(p, q, np.zeros(2), t=1.0)
    law = _filter(lengths, (moving,), target)
    coming = law.solve(p, q, np.zeros(2), t=1.0)
    rows = law.barrier_rows(p, q, np.zeros(2), 1.0)
    np.testing.assert_allclose(coming.h, still.h, rtol=1e-12)
    np.testing.assert_allclose(rows.ht[1], -0.35, rtol=1e-9)
    np.testing.assert_allclose(rows.c[1], 1.0, rtol=1e-9)
    np.testing.assert_array_equal(still.u, np.zeros(2))
    assert np.all(still.multipliers == 0.0)
    G, g = coming.rows
    assert coming.multipliers[1] > 0.0 and np.linalg.norm(coming.u) > 0.1
    np.testing.assert_allclose(G[1] @ coming.u, g[1], atol=1e-9)


def test_a_disc_coming_at_the_shoulder_is_named_as_the_row_no_u_can_meet() -> None:
    """A disc 0.5 m behind the shoulder coming at it at 1 m/s: link 1's nearest point is
    the shoulder, which no u moves (a = 0), and its row asks 0 >= 1; the QP is
    infeasible, u = u_nom and the conflict and the note name that row alone."""
    q = np.array([0.3, 0.6])
    behind = (-0.5 * math.cos(0.3), -0.5 * math.sin(0.3))
    disc = Disc("drone", 0.1, Drift(behind, (math.cos(0.3), math.sin(0.3))))
    law = _filter((1.0, 1.0), (disc,), Target(1.0, 1.0))
    p, w = forward_kinematics(law.geometry, q), np.zeros(2)
    s = law.solve(p, q, w)
    assert np.all(s.rows[0][0] == 0.0) and s.rows[1][0] > 0.9
    assert not s.feasible and s.conflict == ("drone_link1",)
    np.testing.assert_array_equal(s.u, s.u_nom)
    assert law.command(p, q, w, None).note == "infeasible: drone_link1 contradict, u = u_nom"


# Each disc, and how long its run lasts: until the CBF's arm has come within 0.02 m^2
# of it (the pillar's h down to 3.5e-3, the drone's to 8.4e-3), the paper's blind arm
# long past its first contact (at 0.05 s and 1.32 s on MuJoCo).
OBSTACLES = {
    "pillar": (Disc.fixed("pillar", (1.8, 2.5), 0.2), 1.0),
    "drone": (Disc("drone", 0.2, Drift((0.5, 4.5), (0.5, -0.6))), 2.0),
}


@pytest.mark.parametrize("mode", ["kinematic", "dynamic"])
@pytest.mark.parametrize("name", OBSTACLES)
def test_the_filter_keeps_the_arm_off_a_disc_on_its_path(
    scenario2: Scenario, name: str, mode: str
) -> None:
    """Scenario 2, clearance: a pillar on link 2's path, and a disc drifting across it.
    The paper's law blind to the disc (its functions left out) passes through it: on the
    kinematic model a link's axis comes within R + r + delta = 0.225 m of the centre (the
    closed form), on MuJoCo it touches. The CBF law with the disc's rows: no stop, every
    h >= 0 at every sample and step, no contact and a positive clearance."""
    disc, t_final = OBSTACLES[name]
    scenario = dataclasses.replace(scenario2.with_variant("clearance"), obstacles=(disc,))
    names = (f"{name}_link1", f"{name}_link2")
    blind = run(dataclasses.replace(scenario, without=names), mode, t_final=t_final)
    seen = run(scenario.with_law("cbf"), mode, t_final=t_final)
    tr = seen.trajectory
    assert seen.report.summary.stop is None
    assert min(tr.min_W[n] for n in names) >= 0.0
    assert np.min(tr.W[:, [tr.names.index(n) for n in names]]) >= 0.0
    if mode == "dynamic":
        assert blind.trajectory.contacts and tr.contacts == []
        assert min(v for k, v in tr.min_clearance.items() if name in k) > 0.0
    else:
        centres = disc.path.position(blind.trajectory.t)
        reach = link_distances(scenario.geometry.lengths, blind.trajectory.q, centres)
        assert np.min(reach) < disc.radius + scenario.margins().end_effector
