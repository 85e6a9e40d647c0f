"""A law of your own: a joint-space PD toward the target's posture (computed torque).

`lyapunov-arm run scenario1 --mode dynamic --law models/examples/joint_pd.py:JointPD`
runs it; `models/examples/scenario1-joint-pd.toml` names it in its `[law]` table with
its gains in `[law.params]`. On MuJoCo, inverse dynamics turns the acceleration into
torques, tau = M(q) u + b(q, w): a PD on the joint error in acceleration is the classic
computed-torque controller. It ignores the walls; its `barriers` let the loops stop a run
that crosses one of the scenario's avoidance functions.

`CompiledJointPD` is the same law with a kernel (`docs/write-your-own-law.md`): the
compiled physics loop calls `watch` and `command` below, compiled, instead of handing
each step to Python. `--law models/examples/joint_pd.py:CompiledJointPD` runs it.
"""

import numpy as np

from controller import forward_kinematics, inverse_kinematics
from controller.kernel import ANSWERED, Kernel
from controller.laws.lyapunov_kernel import avoidance_data, avoidance_one_of, avoidance_work


class JointPD:
    """u = kp (q* - q) - kd w, q* the inverse kinematics of the target on the start's
    elbow branch; kp [1/s^2] and kd [1/s] from `[law.params]` (defaults 4 and 4)."""

    def __init__(self, setup):
        self.kp = float(setup.params.get("kp", 4.0))
        self.kd = float(setup.params.get("kd", 4.0))
        self.geometry = setup.geometry
        self.target = setup.target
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
        return [float(f.evaluate(p, q, t).value[0]) for f in self.avoidance]


class CompiledJointPD(JointPD):
    """`JointPD` with a kernel: the same u, barriers and reported V, compiled."""

    def kernel(self):
        # data: kp, kd, the target p*, the goal q* (n), then the avoidance functions
        n = len(self.goal)
        gains = (self.kp, self.kd, self.target.x, self.target.y, *self.goal)
        data = np.concatenate((gains, avoidance_data(self.geometry, self.avoidance)))
        return Kernel(watch, command, data, work=avoidance_work(n, len(self.avoidance)))


def watch(t, p, q, w, data, work, W):
    """The barriers into W; V = 1/2 |p - p*|^2 + 1/2 |w|^2, what a file law reports."""
    n = q.shape[0]
    avoidance_one_of(t, p, q, data[4 + n :], work, W)
    e0, e1 = p[0] - data[2], p[1] - data[3]
    rates = 0.0
    for j in range(n):
        rates += w[j] * w[j]
    return 0.5 * (e0 * e0 + e1 * e1) + 0.5 * rates


def command(t, p, q, w, watched, M, b, limit, data, work, u):
    """u = kp (q* - q) - kd w."""
    kp, kd = data[0], data[1]
    for j in range(q.shape[0]):
        u[j] = kp * (data[4 + j] - q[j]) - kd * w[j]
    return ANSWERED
