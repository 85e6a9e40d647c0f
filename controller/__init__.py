"""Lyapunov acceleration control of a two-link planar arm (pure NumPy).

The package implements the controller of Vanualailai & Sharma, "Moving a Robot Arm: An
Interesting Application of the Direct Method of Lyapunov", in the generic form

    V = 1/2 |p - p*|^2 + 1/2 |w|^2 + F(p) * sum_i beta_i / W_i(p, q),
    G = J(p, q)^T dV/dp + dV/dq,            u = -alpha * w - G,

so that dV/dt = -alpha_1 w_1^2 - alpha_2 w_2^2 along the kinematic system (4) for any
set of avoidance functions W_i. It knows nothing of MuJoCo: `sim` owns the physics.
"""

from controller.avoidance import (
    AffineAvoidance,
    AvoidanceFunction,
    AvoidanceValue,
    Margins,
    abs_joint_bound,
    elbow_half_plane,
    end_effector_half_plane,
    joint_bound,
    paper_avoidance_functions,
)
from controller.kinematics import (
    elbow_position,
    end_effector_jacobian,
    forward_kinematics,
    inverse_kinematics,
)
from controller.law import ControlLaw, ControlOutput
from controller.lyapunov import AvoidanceTerm, LyapunovController
from controller.params import ArmGeometry, Gains, ParameterError, Rectangle, Target

__all__ = [
    "AffineAvoidance",
    "ArmGeometry",
    "AvoidanceFunction",
    "AvoidanceTerm",
    "AvoidanceValue",
    "ControlLaw",
    "ControlOutput",
    "Gains",
    "LyapunovController",
    "Margins",
    "ParameterError",
    "Rectangle",
    "Target",
    "abs_joint_bound",
    "elbow_half_plane",
    "elbow_position",
    "end_effector_half_plane",
    "end_effector_jacobian",
    "forward_kinematics",
    "inverse_kinematics",
    "joint_bound",
    "paper_avoidance_functions",
]
