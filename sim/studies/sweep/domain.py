"""The configurations a sweep starts from: the joint box and its grid, the test of D(V),
seeded random samples, and the scenario's own initial state and target configurations."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controller import LyapunovController, inverse_kinematics, link_ends
from sim.choices import Array, BoolArray
from sim.errors import OptionError, ScenarioError
from sim.integrate.batch import states_at_rest
from sim.integrate.kinematic import DOMAIN_EDGE, split_state
from sim.scenario import Scenario


def joint_box(scenario: Scenario) -> tuple[tuple[float, float], ...]:
    """Range of each joint angle that can hold configurations inside D(V) [rad] (n pairs).

    With a rectangle at the shoulder's corner the elbow l1 (cos theta1, sin theta1) must
    be in the first quadrant, so 0 < theta1 < pi/2; without one theta1 is free, as every
    later joint is.
    """
    theta1 = (0.0, math.pi / 2) if scenario.rectangle is not None else (-math.pi, math.pi)
    return theta1, *((-math.pi, math.pi),) * (scenario.geometry.joints - 1)


# The plane of (theta1, theta2): a map's axes unless asked otherwise.
DEFAULT_AXES = (0, 1)


def axis_name(joint: int) -> str:
    """The name of joint `joint` (0-based) on a map's axis: theta1, theta2, ..."""
    return f"theta{joint + 1}"


def check_axes(scenario: Scenario, axes: tuple[int, int]) -> None:
    """Refuse a map's axes (0-based joints) that the arm lacks.

    Raises:
        OptionError: A joint past the arm's last.
    """
    joints = scenario.geometry.joints
    if max(axes) >= joints:
        raise OptionError(
            f"--axes {','.join(map(axis_name, axes))}: {scenario.name}'s arm has {joints} "
            f"joints; allowed: theta1 .. theta{joints}"
        )


def grid_axes(
    scenario: Scenario, n: int, axes: tuple[int, int] = DEFAULT_AXES
) -> tuple[Array, Array]:
    """Cell centres of an n x n grid over `joint_box` of the joints `axes` [rad].

    Cell centres keep the grid off the box's edges, and for even n off theta_k = 0.
    """
    box = joint_box(scenario)
    k = (np.arange(n) + 0.5) / n
    (a1, b1), (a2, b2) = box[axes[0]], box[axes[1]]
    return a1 + (b1 - a1) * k, a2 + (b2 - a2) * k


def grid_configurations(
    scenario: Scenario, first: Array, second: Array, axes: tuple[int, int] = DEFAULT_AXES
) -> Array:
    """Every cell (first[i], second[j]) of two grid axes as joint angles (n1 n2, n), i
    major: the joints `axes` at the cell, every other joint at the scenario's start [rad]."""
    A, B = np.meshgrid(first, second, indexing="ij")
    q = np.tile(np.asarray(scenario.theta0, dtype=float), (A.size, 1))
    q[:, axes[0]], q[:, axes[1]] = A.ravel(), B.ravel()
    return q


# Configurations checked at once: a map of 1000 x 1000 cells is checked a block at a time,
# so that its avoidance gradients never all sit in memory together.
BLOCK = 65_536


def in_domain(scenario: Scenario, controller: LyapunovController, q: Array) -> BoolArray:
    """Which configurations q (m, n), at rest, are inside D(V) with every link's far end
    inside the rectangle."""
    blocks = [_in_domain(scenario, controller, q[i : i + BLOCK]) for i in range(0, len(q), BLOCK)]
    return np.concatenate(blocks) if blocks else np.zeros(0, dtype=bool)


def _in_domain(scenario: Scenario, controller: LyapunovController, q: Array) -> BoolArray:
    p, angles, _ = split_state(states_at_rest(scenario.geometry, q))
    inside = np.ones(len(q), dtype=bool)
    if controller.names:
        with np.errstate(divide="ignore", invalid="ignore"):
            W = controller.avoidance_values(p, angles)
        inside &= np.all(W > DOMAIN_EDGE, axis=1)
    if scenario.rectangle is not None:
        a, b = scenario.rectangle.a, scenario.rectangle.b
        ends = link_ends(scenario.geometry, angles)
        x, y = ends[..., 0], ends[..., 1]
        inside &= np.all((x > 0) & (x < a) & (y > 0) & (y < b), axis=1)
    return inside


# A draw of starts gives up after this many candidates per start asked for.
MAX_DRAWS_PER_START = 100


@dataclass(frozen=True)
class Draw:
    """Configurations drawn uniformly over `joint_box`, those inside the domain kept.

    Attributes:
        q: The kept configurations (m, joints) in the order drawn [rad]; m <= requested.
        requested: How many were asked for.
        drawn: Candidates drawn to find them.
        seed: The generator's seed.
    """

    q: Array
    requested: int
    drawn: int
    seed: int

    @property
    def acceptance(self) -> float:
        """Share of the candidates inside the domain (of those drawn before the last
        round's surplus was cut: a lower bound when the draw stopped early)."""
        return len(self.q) / self.drawn if self.drawn else 0.0


def draw_starts(scenario: Scenario, controller: LyapunovController, count: int, seed: int) -> Draw:
    """Up to `count` configurations uniform over `joint_box` within the domain.

    Drawn by rejection in rounds of 4 count + 64 candidates from one seeded generator
    (the same seed gives the same configurations), until `count` are found or
    `MAX_DRAWS_PER_START` x count candidates are drawn.
    """
    rng = np.random.default_rng(seed)
    box = joint_box(scenario)
    found: list[Array] = []
    total, drawn, budget = 0, 0, MAX_DRAWS_PER_START * count
    while total < count and drawn < budget:
        m = min(4 * count + 64, budget - drawn)
        q = np.column_stack([rng.uniform(low, high, m) for low, high in box])
        q = q[in_domain(scenario, controller, q)]
        found.append(q)
        total += len(q)
        drawn += m
    q = np.concatenate(found)[:count] if found else np.zeros((0, len(box)))
    return Draw(q, count, drawn, seed)


def random_configurations(
    scenario: Scenario, controller: LyapunovController, count: int, seed: int
) -> Array:
    """`count` configurations (count, n) uniform over `joint_box` within the domain [rad]
    (`draw_starts`).

    Raises:
        ScenarioError: Fewer found in `MAX_DRAWS_PER_START` x count candidates.
    """
    draw = draw_starts(scenario, controller, count, seed)
    if len(draw.q) < count:
        raise ScenarioError(
            f"{scenario.name}: D(V) is too small to sample {count} states: "
            f"{len(draw.q)} of {draw.drawn} drawn over the joint box are inside"
        )
    return draw.q


def initial_state(scenario: Scenario) -> Array:
    """The scenario's own initial state with x1, x2 = FK(theta0) (2 + 2 n,)."""
    return scenario.initial_state(fk_start=True)


def target_configurations(scenario: Scenario) -> Array:
    """Both inverse-kinematics solutions (theta1, theta2) of the target (2, 2) [rad]."""
    return inverse_kinematics(scenario.geometry, np.array((scenario.target.x, scenario.target.y)))
