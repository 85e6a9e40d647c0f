"""A sampled closed-loop run and the measures the reports are made of."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sim.choices import Array
from sim.json_document import TIME
from sim.stop import Stop


@dataclass(frozen=True)
class Contact:
    """An active contact between an arm geom and an obstacle geom.

    Attributes:
        t: Simulated time [s].
        geom1: Arm geom name.
        geom2: Obstacle geom name.
        depth: Penetration depth, -dist, >= 0 when the geoms overlap [m].
    """

    t: float = field(metadata=TIME)
    geom1: str
    geom2: str
    depth: float


@dataclass(frozen=True)
class ContactEpisode:
    """One contiguous stretch of contact between an arm geom and an obstacle geom.

    Attributes:
        geom1: Arm geom name.
        geom2: Obstacle geom name.
        start: Time of the first physics step in contact [s].
        end: Time of the last physics step in contact [s].
        max_depth: Deepest penetration during the stretch [m].
    """

    geom1: str
    geom2: str
    start: float = field(metadata=TIME)
    end: float = field(metadata=TIME)
    max_depth: float


def contact_episodes(contacts: list[Contact], dt: float) -> list[ContactEpisode]:
    """Contact records (one per physics step and pair) merged into stretches per pair.

    Records of one pair at consecutive steps (times dt apart, within half a step) are
    one episode; a step without contact between them starts a new one.

    Args:
        contacts: Records in time order, as the physics loop collects them.
        dt: Physics timestep [s].

    Returns:
        The episodes ordered by start time, then by pair.
    """
    open_: dict[tuple[str, str], list[float]] = {}  # pair -> [start, end, max_depth]
    done: list[ContactEpisode] = []
    for c in contacts:
        pair = (c.geom1, c.geom2)
        episode = open_.get(pair)
        if episode is not None and c.t - episode[1] > 1.5 * dt:
            done.append(ContactEpisode(*pair, *episode))
            episode = None
        if episode is None:
            open_[pair] = [c.t, c.t, c.depth]
        else:
            episode[1] = c.t
            episode[2] = max(episode[2], c.depth)
    done += [ContactEpisode(*pair, *episode) for pair, episode in open_.items()]
    return sorted(done, key=lambda e: (e.start, e.geom1, e.geom2))


@dataclass
class Trajectory:
    """States sampled at a fixed output step.

    Attributes:
        t: Times (n,) [s].
        p: End-effector positions (n, 2) [m].
        q: Joint angles (n, 2) [rad].
        w: Joint rates (n, 2) [rad/s].
        V: Lyapunov function (n,).
        W: Avoidance function values (n, k), columns named by `names`.
        names: Avoidance function names.
        tau: Joint torques applied during the step that starts at each sample (n, 2)
            [N m], dynamic runs only.
        stop: Why the run ended before t_final, or None.
        min_W: Smallest value of each W_i over every step of the run, not just samples.
        contacts: Active arm-obstacle contacts, one record per physics step and pair,
            dynamic runs only.
        contact_episodes: The same merged into contiguous stretches per pair.
        clearance: Signed distance of each arm-obstacle pair at each sample (n, m) [m],
            dynamic runs only; columns named by `clearance_names`.
        clearance_names: "ARM_GEOM|OBSTACLE_GEOM" of each column of `clearance`.
        min_clearance: Smallest signed distance per pair over every step [m].
        saturated_steps: Steps at which a motor could not give the torque asked for.
        law_notes: What the law had to give up (a CBF QP without its torque rows, or with
            no answer), each with its number of control updates and the first time [s].
        mocap_names: The moving obstacles of a dynamic run, in `mocap_positions` order.
        mocap_positions: Where MuJoCo had each moving obstacle at each sample (n, m, 2)
            [m], dynamic runs only.
    """

    t: Array
    p: Array
    q: Array
    w: Array
    V: Array
    W: Array
    names: tuple[str, ...]
    tau: Array | None = None
    stop: Stop | None = None
    min_W: dict[str, float] = field(default_factory=dict)
    contacts: list[Contact] = field(default_factory=list)
    contact_episodes: list[ContactEpisode] = field(default_factory=list)
    clearance: Array | None = None
    clearance_names: tuple[str, ...] = ()
    min_clearance: dict[str, float] = field(default_factory=dict)
    saturated_steps: int = 0
    law_notes: dict[str, tuple[int, float]] = field(default_factory=dict)
    mocap_names: tuple[str, ...] = ()
    mocap_positions: Array | None = None

    def distance(self, target: tuple[float, float]) -> Array:
        """End-effector distance to the target at each sample [m]."""
        return np.hypot(self.p[:, 0] - target[0], self.p[:, 1] - target[1])


def time_to_reach(t: Array, distance: Array, tolerance: float) -> float | None:
    """First sample time after which the distance stays within `tolerance`.

    None when the last sample is still outside it.
    """
    outside = np.flatnonzero(distance > tolerance)
    if outside.size == 0:
        return float(t[0])
    if outside[-1] == len(t) - 1:
        return None
    return float(t[outside[-1] + 1])


def largest_increase(V: Array) -> float:
    """Largest increase of V between consecutive samples (0 when V never rises)."""
    return float(max(0.0, np.max(np.diff(V)))) if len(V) > 1 else 0.0
