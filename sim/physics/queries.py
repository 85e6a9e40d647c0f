"""Geometric queries on the physics: arm-obstacle contacts and clearances.

Kept apart from the control loop (`sim.physics.loop`), as dm_control keeps its physics
queries apart from the task logic.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco

from sim.common import Array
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

    def contacts(self, data: mujoco.MjData) -> list[Contact]:
        """Active arm-obstacle and arm-arm contacts now.

        A contact MuJoCo lists is active when its distance is below its margin minus gap
        (`includemargin`); with a margin set, farther ones are listed but exert no force.
        """
        if data.ncon == 0:
            return []
        found = []
        for c in data.contact[: data.ncon]:
            g1, g2 = int(c.geom1), int(c.geom2)
            if g2 in self.arm_ids:
                g1, g2 = g2, g1
            touches = g2 in self.obstacle_ids or g2 in self.arm_ids
            if g1 in self.arm_ids and touches and c.dist < c.includemargin:
                found.append(Contact(float(data.time), self.names[g1], self.names[g2], -c.dist))
        return found

    def clearances(self, data: mujoco.MjData) -> Array:
        """Signed distance of each pair, in `clearance_names` order [m]."""
        return data.sensordata[: len(self.clearance_names)].copy()
