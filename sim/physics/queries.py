"""Geometric queries on the physics: arm-obstacle contacts and clearances.

Kept apart from the control loop (`sim.physics.loop`), as dm_control keeps its physics
queries apart from the task logic.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import mujoco
import numpy as np

from sim.choices import Array
from sim.physics.contacts import ARM, OBSTACLE, record_contacts
from sim.physics.scene import obstacle_names
from sim.scenario import Scenario
from sim.trajectory import Contact


@dataclass(frozen=True)
class GeomQueries:
    """Contacts and clearances of the arm geoms of a compiled scene: with obstacle geoms,
    and with each other where the model lets links collide (a generated arm does)."""

    arm_ids: frozenset[int]
    obstacle_ids: frozenset[int]
    clearance_names: tuple[str, ...]
    names: dict[int, str]

    @classmethod
    def of(cls, model: mujoco.MjModel, scenario: Scenario) -> GeomQueries:
        arm = frozenset(model.geom(g).id for g in scenario.arm.link_geoms)
        obstacles = frozenset(model.geom(g).id for g in obstacle_names(scenario))
        clearance = tuple(model.sensor(i).name for i in range(model.nsensor))
        names = {i: model.geom(i).name for i in arm | obstacles}
        return cls(arm, obstacles, clearance, names)

    @functools.cached_property
    def kinds(self) -> np.ndarray:
        """Each geom's bits for `record_contacts`: ARM, OBSTACLE or none (geoms,)."""
        kinds = np.zeros(max(self.names, default=-1) + 1, np.int8)
        kinds[list(self.arm_ids)] |= ARM
        kinds[list(self.obstacle_ids)] |= OBSTACLE
        return kinds

    def record(self, data: mujoco.MjData, ids: np.ndarray, values: Array, count: int) -> int:
        """Append the active contacts now, read through the bindings, to the records
        (`record_contacts`, which has room for `data.ncon` more); the records now."""
        listed = data.contact
        return int(
            record_contacts(
                data.ncon,
                data.time,
                np.ascontiguousarray(listed.dist),
                np.ascontiguousarray(listed.includemargin),
                np.ascontiguousarray(listed.geom),
                self.kinds,
                ids,
                values,
                count,
            )
        )

    def contacts(self, data: mujoco.MjData) -> list[Contact]:
        """Active arm-obstacle and arm-arm contacts now."""
        ids, values = np.empty((data.ncon, 2), np.int32), np.empty((data.ncon, 2))
        count = self.record(data, ids, values, 0)
        return self.as_contacts(ids[:count], values[:count])

    def as_contacts(self, ids: np.ndarray, values: Array) -> list[Contact]:
        """Records of `record_contacts` as contacts, by geom name."""
        names = self.names
        return [
            Contact(t, names[g1], names[g2], depth)
            for (g1, g2), (t, depth) in zip(ids.tolist(), values.tolist(), strict=True)
        ]

    def clearances(self, data: mujoco.MjData) -> Array:
        """Signed distance of each pair, in `clearance_names` order [m]."""
        return data.sensordata[: len(self.clearance_names)].copy()
