"""A law of your own: a joint-space PD toward the target's posture (computed torque).

`lyapunov-arm run scenario1 --mode dynamic --law models/examples/joint_pd.py:JointPD`
runs it; `models/examples/scenario1-joint-pd.toml` names it in its `[law]` table with
its gains in `[law.params]`. On MuJoCo, inverse dynamics turns the acceleration into
torques, tau = M(q) u + b(q, w): a PD on the joint error in acceleration is the classic
computed-torque controller. It ignores the walls; its `barriers` let the loops stop a run
that crosses one of the scenario's avoidance functions.
"""

import numpy as np

from controller import forward_kinematics, inverse_kinematics


class JointPD:
    """u = kp (q* - q) - kd w, q* the inverse kinematics of the target on the start's
    elbow branch; kp [1/s^2] and kd [1/s] from `[law.params]` (defaults 4 and 4)."""

    def __init__(self, setup):
        self.kp = float(setup.params.get("kp", 4.0))
        self.kd = float(setup.params.get("kd", 4.0))
        self.geometry = setup.geometry
        self.avoidance = setup.avoidance
        self.barrier_names = tuple(f.name for f in setup.avoidance)
        target = np.array([setup.target.x, setup.target.y])
        branches = inverse_kinematics(setup.geometry, target)  # elbow one way, the other
        elbow = np.sign(setup.theta0[1])
        self.goal = next(g for g in branches if np.sign(g[1]) == elbow)

    def acceleration(self, t, q, w):
        return self.kp * (self.goal - q) - self.kd * w

    def barriers(self, t, q, w):
        p = forward_kinematics(self.geometry, q)
        return [float(f.evaluate(p, q).value[0]) for f in self.avoidance]
