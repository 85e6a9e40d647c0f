"""Inverse dynamics: the motor commands that give the arm a commanded acceleration.

The recipe of MuJoCo's LQR tutorial: set qacc, call mj_inverse, map qfrc_inverse to ctrl
through the motors' gear; a forward pass then gives back qacc (`tests/test_physics_scene.py`).
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np

from sim.choices import Array
from sim.errors import ModelError


class InverseDynamics:
    """Motor commands that give the arm a commanded joint acceleration.

    The controller's model of the arm is the free rigid body: a copy of the plant's model
    with contacts and sensors off, so that tau = M(q) u + c(q, w) + g(q) holds and a
    contact acts on the plant as the disturbance it is (mj_inverse on the plant's own data
    would add exactly the torque that cancels the contact force, pushing through walls).
    """

    def __init__(self, model: mujoco.MjModel, mass_scale: float = 1.0) -> None:
        """Prepare the controller's model.

        Args:
            model: The plant's model.
            mass_scale: Factor on every body's mass and inertia in the controller's
                model (1 for an exact model).
        """
        self.model = copy.copy(model)
        self.model.opt.disableflags |= (
            mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_SENSOR
        )
        self.model.body_mass[:] *= mass_scale
        self.model.body_inertia[:] *= mass_scale
        self.data = mujoco.MjData(self.model)
        if np.any(model.actuator_trntype != mujoco.mjtTrn.mjTRN_JOINT):
            raise ModelError("every actuator must drive a joint directly (motor on a hinge)")
        joints = model.actuator_trnid[:, 0]
        self.dofs = model.jnt_dofadr[joints]
        self.gear = model.actuator_gear[:, 0].copy()

    def dynamics(self, qpos: Array, qvel: Array) -> tuple[Array, Array]:
        """M(q) and b(q, w) of tau = M u + b in motor units, on the controller's model.

        mj_inverse at qacc = 0 gives b = qfrc_bias - qfrc_passive (what holds the arm at
        zero acceleration) and computes the inertia, which mj_fullM expands; both are
        taken at the motors' dofs and divided by their gear, as `torques` maps them.
        """
        d = self.data
        d.qpos[:] = qpos
        d.qvel[:] = qvel
        d.qacc[:] = 0.0
        mujoco.mj_inverse(self.model, d)
        full = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, d, full)
        rows = full[np.ix_(self.dofs, self.dofs)] / self.gear[:, None]
        return rows, d.qfrc_inverse[self.dofs] / self.gear

    def torques(self, qpos: Array, qvel: Array, qacc: Array) -> Array:
        """ctrl such that the motors' generalized force equals qfrc_inverse.

        A motor on a hinge with gear g applies qfrc_actuator[dof] = g * ctrl.
        """
        d = self.data
        d.qpos[:] = qpos
        d.qvel[:] = qvel
        d.qacc[:] = qacc
        mujoco.mj_inverse(self.model, d)
        return d.qfrc_inverse[self.dofs] / self.gear
